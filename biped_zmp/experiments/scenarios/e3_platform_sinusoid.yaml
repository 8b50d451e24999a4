# E3 (paper section 8, Fig. 24): a sinusoid in the platform's position.
#
# Documented choices:
# * Frequency 0.5 Hz: a slow platform motion, three periods after a one-period fade-in fit a
#   9 s run.  Margins, means and amplitudes are taken over the last two whole periods,
#   t in [5, 9] s (MetricSpec.analysis_*), after the fade-in (1-3 s) and one settling period.
# * Amplitude chosen once so that the open-loop margin is about the paper's 0.2: from the
#   statics (1.33 ZMP units per rad of tilt) and a short open-loop calibration run (0.1 rad
#   gave an open-loop margin of 0.175 at 0.5 Hz), 0.114 rad gives 0.200.
# * Case level_mean (the claim's case): the tilt oscillates about level, A sin(w t).
# * Case tilted_mean (a reading, reported alongside, not the claim's case): the paper says
#   the closed loop "rejects the mean only" and halves the margin (0.2 -> 0.1), which implies
#   an open-loop ZMP with a mean of about half its peak, i.e. the platform oscillating about a
#   tilted mean.  Tilt = A' (mean, 1 s cosine ramp at t = 1 s) + A' sin(w (t - 2)); A' =
#   0.065 rad was chosen the same way (open-loop margin 0.199: mean -0.086, amplitude 0.113).
name: e3_platform_sinusoid
description: >-
  Platform tilt sinusoid at 0.5 Hz, amplitude set once for an open-loop ZMP margin of about
  0.2; closed loop (eq. 16) against its open-loop counterpart.
experiment: E3
paper_figure: 24
cases:
  - name: level_mean
    description: 0.114 rad, 0.5 Hz platform tilt sinusoid about level from t = 1 s.
    duration_s: 9.0
    closed_loop: true
    open_loop_counterpart: true
    controller: eq16
    disturbances:
      platform_sinusoids:
        - {amplitude_rad: 0.114, frequency_hz: 0.5, start_time_s: 1.0}
    metrics:
      analysis_start_s: 5.0
      analysis_end_s: 9.0
  - name: tilted_mean
    description: >-
      0.065 rad, 0.5 Hz platform tilt sinusoid about a 0.065 rad mean tilt (the reading of
      "rejects the mean only").
    duration_s: 9.0
    closed_loop: true
    open_loop_counterpart: true
    controller: eq16
    disturbances:
      platform_steps:
        - {amplitude_rad: 0.065, start_time_s: 1.0, rise_time_s: 1.0}
      platform_sinusoids:
        - {amplitude_rad: 0.065, frequency_hz: 0.5, start_time_s: 2.0}
    metrics:
      analysis_start_s: 5.0
      analysis_end_s: 9.0
