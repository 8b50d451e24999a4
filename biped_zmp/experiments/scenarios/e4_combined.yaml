# E4 (paper section 8, Fig. 25): platform rotation combined with 1 kg masses on the foot.
#
# Documented choices:
# * Rotation: the platform tilts over 1 s from t = 1 s, stays there, and returns to level over
#   1 s from t = 7 s (two cosine-ramped steps), by E2's rule (amplitude_rule,
#   static_tilt_shift: a static ZMP shift of 0.026, so the two experiments are comparable):
#   the 0.02 rad written below is the probe.
# * The paper (sec. 8.4): "rotating the platform and by placing/withdrawing masses on the foot
#   surface (1 kg) ... the stability margin for the ZMP is kept below 0.1".
# * Masses: 1 kg at the front (+0.09 m) placed at t = 3 s, 1 kg at the rear (-0.08 m) placed
#   at t = 5 s, both removed at t = 9 s; 11 s in all.
# * Margin (the paper's "ZMP stability margin", max |ZMP - reference|) over the whole run
#   from the first event (t = 1 s).
name: e4_combined
description: >-
  Platform rotation (over 1 s at t = 1 s, sized by E2's rule, back at t = 7 s) with 1 kg at the front
  (t = 3 s) and 1 kg at the rear (t = 5 s), both removed at t = 9 s.
experiment: E4
paper_figure: 25
cases:
  - name: rotation_and_masses
    description: Platform rotation plus 1 kg front and 1 kg rear masses.
    duration_s: 11.0
    closed_loop: true
    open_loop_counterpart: true
    controller: eq16
    disturbances:
      platform_steps:
        - {amplitude_rad: 0.02, start_time_s: 1.0, rise_time_s: 1.0}
        - {amplitude_rad: -0.02, start_time_s: 7.0, rise_time_s: 1.0}
      foot_loads:
        - {mass_kg: 1.0, position_m: 0.09, place_time_s: 3.0, remove_time_s: 9.0}
        - {mass_kg: 1.0, position_m: -0.08, place_time_s: 5.0, remove_time_s: 9.0}
    amplitude_rule: {measure: static_tilt_shift, target: 0.026}
