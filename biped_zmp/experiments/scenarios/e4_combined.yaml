# E4 (paper section 8.4, Fig. 25): platform motion combined with 1 kg masses on the foot.
#
# The paper (sec. 8.4): "rotating the platform and by placing/withdrawing masses on the foot
# surface (1 kg) ... the stability margin for the ZMP is kept below 0.1"; Fig. 25's caption:
# "a combination of sinusoidal platform movement and with the placement of masses".
#
# Documented choices:
# * Platform: E3's one-sided profile (a tilt step of A with a 2 s cosine ramp from t = 1 s, plus
#   A sin(2 pi 0.168 (t - 3)) faded in over one period), at 0.168 Hz where |S| of eq. 9 with
#   eq. 16 crosses 1.
# * Masses, placed and removed while the platform swings: 1 kg at the front (+0.09 m) from
#   t = 10 s to 16 s, 1 kg at the rear (-0.08 m) from 13 s to 19 s.
# * Amplitude by rule on the whole combination (amplitude_rule, open_margin): the open-loop
#   margin is E3's paper number 0.2 (case sinusoid_and_masses, the claim E4.margin), or the
#   trunk's static reach (case sinusoid_and_masses_in_reach, E4.margin_in_reach, a rescaled
#   variant).  At 0.2 the rule scales the platform amplitudes only and the paper's 1 kg masses
#   stay; their static shifts (+0.029 and -0.026, m x / ((M + m) L/2)) do not scale, so the
#   open-loop margin is affine in the amplitude, not proportional, and a linear rule lands on
#   its target only from a probe near the answer: 0.125 rad for 0.2 (from 0.05 rad the rule
#   missed by -17 %).  The front mass alone moves the open loop by 1.1 x the reach, so the
#   in-reach case scales the masses with the platform (scale_foot_loads): the disturbance is
#   scaled as a whole, and the rule lands on its target from the 0.05 rad, 1 kg probe.
# * The claim: margin (max |ZMP - reference|) over the two whole periods t in [9, 20.9] s at
#   most 0.1 and below the open loop's; rescaled, at most (0.1 / 0.2) x the open loop's (the
#   paper's bound against the open-loop margin of its disturbance).
name: e4_combined
description: >-
  E3's one-sided 0.168 Hz platform sinusoid with 1 kg at the front (10-16 s) and 1 kg at the
  rear (13-19 s), at the amplitude whose open-loop margin is 0.2 and at the trunk's reach.
experiment: E4
paper_figure: 25
cases:
  - &combined
    name: sinusoid_and_masses
    description: One-sided 0.168 Hz platform sinusoid, open-loop margin 0.2, plus 1 kg masses.
    duration_s: 20.9
    closed_loop: true
    open_loop_counterpart: true
    controller: eq16
    disturbances:
      platform_steps:
        - {amplitude_rad: 0.125, start_time_s: 1.0, rise_time_s: 2.0}
      platform_sinusoids:
        - {amplitude_rad: 0.125, frequency_hz: 0.168, start_time_s: 3.0}
      foot_loads: &masses
        - {mass_kg: 1.0, position_m: 0.09, place_time_s: 10.0, remove_time_s: 16.0}
        - {mass_kg: 1.0, position_m: -0.08, place_time_s: 13.0, remove_time_s: 19.0}
    amplitude_rule: {measure: open_margin, target: 0.2}
    metrics:
      analysis_start_s: 9.0
      analysis_end_s: 20.9
  - <<: *combined
    name: sinusoid_and_masses_in_reach
    description: >-
      The same with the rule's open-loop margin target at the trunk's static reach (rescaled:
      platform and masses scaled together, since the 1 kg masses alone exceed it).
    disturbances:
      platform_steps:
        - {amplitude_rad: 0.05, start_time_s: 1.0, rise_time_s: 2.0}
      platform_sinusoids:
        - {amplitude_rad: 0.05, frequency_hz: 0.168, start_time_s: 3.0}
      foot_loads: *masses
    amplitude_rule:
      {measure: open_margin, target: 1.0, relative_to: static_reach, scale_foot_loads: true}
