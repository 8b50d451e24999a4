# E2 (paper section 8, Fig. 23): a step in the platform's position.
#
# Documented choices:
# * The platform's one degree of freedom is a tilt (biped_zmp.model.disturbances), positive
#   heel down.
#   A step at t = 1 s with a cosine ramp of 0.2 s: a fast step, whose acceleration
#   (pi^2 A / (2 T^2), 2.5 rad/s^2 per 0.02 rad) produces the "complex transient".  The
#   static open-loop ZMP shift is -h_com tan(A) / (L/2) (the centre of mass tilts with the
#   robot: 0.067 m above the sole at the default calibration, 0.13 m at ankle_coefficient).
# * Size by rule (amplitude_rule, static_tilt_shift): the tilt whose static open-loop ZMP shift
#   is 0.026, the 1 kg rear mass's (1 x 0.08 / (30.65 x 0.1)), the largest E1 load inside the
#   trunk's reach.  The 0.02 rad written below is the probe; it is the rule's tilt under the
#   ankle-coefficient calibration, and 0.0387 rad under the printed-ratio default, whose lower
#   centre of mass moves the ZMP half as far per rad of tilt.
# * Case fixed_tilt (a sensitivity case, not the claim's): the same 0.02 rad step under every
#   calibration.
# * The paper (sec. 8.2): "the controller is able to stabilize the robot in about 4 s".
# * 7 s after the step: the claim range is 2-6 s.
# * Settling band as in E1: 10 % of the open-loop ZMP step, at least 0.002.
name: e2_platform_step
description: >-
  Platform tilt step (0.2 s ramp) at t = 1 s, sized for the 1 kg rear mass's static ZMP shift
  (0.026; fixed_tilt: 0.02 rad under every calibration); closed loop (eq. 16) against its
  open-loop counterpart.
experiment: E2
paper_figure: 23
cases:
  - &base
    name: tilt_step
    description: Platform tilt step at 1 s (0.2 s cosine ramp), static ZMP shift 0.026.
    duration_s: 8.0
    closed_loop: true
    open_loop_counterpart: true
    controller: eq16
    disturbances:
      platform_steps:
        - {amplitude_rad: 0.02, start_time_s: 1.0, rise_time_s: 0.2}
    amplitude_rule: {measure: static_tilt_shift, target: 0.026}
    metrics:
      settling_band_fraction: 0.1
      settling_band_min: 0.002
  - <<: *base
    name: fixed_tilt
    description: Sensitivity case, the 0.02 rad step under every calibration.
    amplitude_rule: null
