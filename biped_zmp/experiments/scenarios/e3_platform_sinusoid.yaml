# E3 (paper section 8.3, Fig. 24): a sinusoid in the platform's position.
#
# The paper: "the controller is only able to stabilize the mean changes of the reference
# signal.  However, this control action is very valuable, because it permits us to maximize the
# robot ZMP stability margin (before it was 0.2 and now it is 0.1 ...)".
#
# Reading: halving the margin by rejecting "only the mean" needs an open-loop ZMP whose mean is
# about its amplitude (0.1 + 0.1 -> 0.1), i.e. a platform oscillating to one side of level, at
# a frequency where the loop neither attenuates nor amplifies the oscillation (|S| about 1).
#
# Documented choices:
# * Frequency 0.168 Hz: where |S(j w)| of eq. 9 with eq. 16 crosses 1 (w = 1.058 rad/s;
#   tests/test_experiments_readings.py recomputes it).  Period 5.95 s.
# * One-sided profile: a tilt step of A (cosine ramp of 2 s from t = 1 s) plus A sin(w (t - 3))
#   faded in over one period (from t = 3 s): after t = 8.95 s the tilt swings between 0 and 2A.
# * Margins, means and amplitudes over the two whole periods t in [9, 20.9] s.
# * Amplitudes by rule (amplitude_rule), so that they follow the calibration: A is scaled from
#   the probe value written below until the open-loop margin is
#   - the paper's 0.2 (case one_sided, the claim E3.margin), or
#   - the trunk's static reach (case one_sided_in_reach, the claim E3.margin_in_reach): the
#     open-loop ZMP stays inside what the trunk can correct.
# * Case level_mean (a sensitivity case, not a claim): the earlier reading, a sinusoid about
#   level at 0.5 Hz (|S| = 1.77 there: the loop amplifies), scaled to an open-loop margin of 0.2.
name: e3_platform_sinusoid
description: >-
  One-sided platform tilt sinusoid at 0.168 Hz (|S| = 1), open-loop margin 0.2 (the paper's)
  and inside the trunk's reach; zero-mean 0.5 Hz sinusoid as a sensitivity case; closed loop
  (eq. 16) against the open loop.
experiment: E3
paper_figure: 24
cases:
  - &one_sided
    name: one_sided
    description: One-sided 0.168 Hz tilt sinusoid, open-loop ZMP margin 0.2 (the paper's).
    duration_s: 20.9
    closed_loop: true
    open_loop_counterpart: true
    controller: eq16
    disturbances:
      platform_steps:
        - {amplitude_rad: 0.05, start_time_s: 1.0, rise_time_s: 2.0}
      platform_sinusoids:
        - {amplitude_rad: 0.05, frequency_hz: 0.168, start_time_s: 3.0}
    amplitude_rule: {measure: open_margin, target: 0.2}
    metrics:
      analysis_start_s: 9.0
      analysis_end_s: 20.9
  - <<: *one_sided
    name: one_sided_in_reach
    description: The same profile with the open-loop ZMP margin at the trunk's static reach.
    amplitude_rule: {measure: open_margin, target: 1.0, relative_to: static_reach}
  - name: level_mean
    description: Sensitivity case, 0.5 Hz tilt sinusoid about level, open-loop margin 0.2.
    duration_s: 9.0
    closed_loop: true
    open_loop_counterpart: true
    controller: eq16
    disturbances:
      platform_sinusoids:
        - {amplitude_rad: 0.1, frequency_hz: 0.5, start_time_s: 1.0}
    amplitude_rule: {measure: open_margin, target: 0.2}
    metrics:
      analysis_start_s: 5.0
      analysis_end_s: 9.0
