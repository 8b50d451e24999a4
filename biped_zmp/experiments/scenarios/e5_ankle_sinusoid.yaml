# E5 (paper section 9, Fig. 26): sinusoid in the ankle joint position, with and without the
# feedforward K_FF = 1.25 from the ankle reference speed to the trunk speed set point.
#
# Documented choices:
# * Ankle motor reference 50 + 50 sin(2 pi 0.25 (t - 1)) motor rad (one-period fade-in,
#   i.e. a leg swing of about +-0.035 rad): 0.25 Hz keeps the ankle reference speed
#   (79 motor rad/s) and K_FF times it (98) well below the trunk set point's 250 motor rad/s
#   limit and the motors' 308 rad/s no-load speed, so the comparison is not decided by
#   saturation.  The paper prints neither amplitude nor frequency.
# * Margins over the last two whole periods, t in [5, 13] s.
# * Case ff (K_FF = 1.25, the paper's value) against no_ff (K_FF = 0): the claim.
# * Case ff_opposite_sign (K_FF = -1.25): a sign check reported with the claim, not the
#   paper's value.  In this model's conventions (README) a positive ankle motor motion and a
#   positive trunk motor motion both move the ZMP toward the heel, so a compensating
#   feedforward needs K_FF < 0.
name: e5_ankle_sinusoid
description: >-
  Ankle motor sinusoid of 50 motor rad at 0.25 Hz from t = 1 s; closed loop (eq. 16) with
  K_FF = 0 and K_FF = 1.25 (and -1.25 as a sign check).
experiment: E5
paper_figure: 26
cases:
  - &base
    name: no_ff
    description: Closed loop without feedforward (K_FF = 0).
    duration_s: 13.0
    closed_loop: true
    open_loop_counterpart: true
    controller: eq16
    k_ff: 0.0
    disturbances:
      ankle_sinusoid: {amplitude_motor_rad: 50.0, frequency_hz: 0.25, start_time_s: 1.0}
    metrics:
      analysis_start_s: 5.0
      analysis_end_s: 13.0
  - <<: *base
    name: ff
    description: Closed loop with the paper's feedforward K_FF = 1.25.
    open_loop_counterpart: false
    k_ff: 1.25
  - <<: *base
    name: ff_opposite_sign
    description: "Sign check (not the paper's value), K_FF = -1.25."
    open_loop_counterpart: false
    k_ff: -1.25
