# E5 (paper section 9, Fig. 26): sinusoid in the ankle joint position, with and without the
# feedforward from the ankle reference speed to the trunk speed set point.
#
# The paper: "the robot stability is disturbed by inputting to the ankle joint a sinusoidal
# signal (in position) ... the controller keeps the ZMP stability margin bounded by 0.1"; then
# "the feedforward terms with K_FF^T = [1.25] are added ... the new controller structure has
# been able to substantially improve the stability margin up to a value of 0.04, i.e., the
# stability margin has been improved 2.5 times".
#
# Documented choices:
# * Ankle motor reference 50 + A sin(2 pi 0.25 (t - 1)) motor rad, one-period fade-in; the
#   paper prints neither amplitude nor frequency.  At 0.25 Hz, 1.25 x the ankle's peak speed
#   is 1.25 x 2 pi 0.25 A = 1.96 A motor rad/s: 225-233 at the in-reach amplitude (115-119
#   motor rad under the default calibration, across a roundoff ensemble), under the trunk set
#   point's 250 motor rad/s limit; 589 at the paper's-margin amplitude (the rule wants 461,
#   clipped to 300), far above it.
# * Margins over the last two whole periods, t in [5, 13] s.
# * Amplitudes by rule (amplitude_rule):
#   - the paper's: the closed loop without feedforward keeps the margin at 0.1 (case no_ff,
#     from the 50 motor rad probe);
#   - inside the reach: the open-loop ZMP margin at 0.65 x the trunk's static reach (case
#     no_ff_in_reach, from a 115 motor rad probe near the answer: the open-loop margin is not
#     proportional to A at small amplitudes, and from 50 motor rad a 0.8 x target landed at
#     0.64 x), so that the trunk can cancel the ankle's effect statically and 1.25 x the
#     ankle's peak speed stays under the trunk speed set point's 250 motor rad/s (0.8 x would
#     need about 150 motor rad, 290 motor rad/s).
#   A rule amplitude beyond the ankle's end stops is clipped and reported.
# * The feedforward's sign: the printed estimate (Delta_hat's rows, sec. 8) has both motors
#   move the ZMP the same way, so the compensating K_FF in this model's conventions is
#   -1.25 (k_ff_rule: compensating takes the sign from the estimate; README conventions).  The
#   literal +1.25 is kept as a sign check (cases ff_literal, ff_literal_in_reach).
name: e5_ankle_sinusoid
description: >-
  Ankle motor sinusoid at 0.25 Hz from t = 1 s, at the paper's margin (0.1 without
  feedforward) and inside the trunk's reach; closed loop (eq. 16) with K_FF = 0, the
  compensating |K_FF| = 1.25 and the literal +1.25.
experiment: E5
paper_figure: 26
cases:
  - &base
    name: no_ff
    description: Closed loop without feedforward (K_FF = 0), amplitude for a margin of 0.1.
    duration_s: 13.0
    closed_loop: true
    open_loop_counterpart: true
    controller: eq16
    k_ff: 0.0
    disturbances:
      ankle_sinusoid: {amplitude_motor_rad: 50.0, frequency_hz: 0.25, start_time_s: 1.0}
    amplitude_rule: {measure: closed_margin, target: 0.1}
    metrics:
      analysis_start_s: 5.0
      analysis_end_s: 13.0
  - <<: *base
    name: ff
    description: Compensating feedforward |K_FF| = 1.25 (sign from the printed estimate).
    open_loop_counterpart: false
    k_ff: 1.25
    k_ff_rule: compensating
    amplitude_rule: {from_case: no_ff}
  - <<: *base
    name: ff_literal
    description: "Sign check: the literal K_FF = +1.25 in this model's conventions."
    open_loop_counterpart: false
    k_ff: 1.25
    amplitude_rule: {from_case: no_ff}
  - <<: *base
    name: no_ff_in_reach
    description: Without feedforward, open-loop margin at 0.65 x the trunk's static reach.
    disturbances: &in_reach
      ankle_sinusoid: {amplitude_motor_rad: 115.0, frequency_hz: 0.25, start_time_s: 1.0}
    amplitude_rule: {measure: open_margin, target: 0.65, relative_to: static_reach}
  - <<: *base
    name: ff_in_reach
    description: Compensating |K_FF| = 1.25 at the in-reach amplitude.
    disturbances: *in_reach
    open_loop_counterpart: false
    k_ff: 1.25
    k_ff_rule: compensating
    amplitude_rule: {from_case: no_ff_in_reach}
  - <<: *base
    name: ff_literal_in_reach
    description: "Sign check at the in-reach amplitude: the literal K_FF = +1.25."
    disturbances: *in_reach
    open_loop_counterpart: false
    k_ff: 1.25
    amplitude_rule: {from_case: no_ff_in_reach}
