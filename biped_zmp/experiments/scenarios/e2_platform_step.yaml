# E2 (paper section 8, Fig. 23): a step in the platform's position.
#
# Documented choices:
# * The platform's one degree of freedom is a tilt (biped_zmp.model.disturbances), positive
#   heel down.
#   Step of 0.02 rad (1.15 deg) at t = 1 s, cosine ramp of 0.2 s: a fast step, whose
#   acceleration (pi^2 A / (2 T^2) = 2.5 rad/s^2) produces the "complex transient".  Static
#   open-loop ZMP shift about -0.027 (the centre of mass 0.13 m above the sole tilts with the
#   robot: 1.33 ZMP units per rad), about the 1 kg load's size and inside the trunk's
#   authority (+-0.04).
# * 7 s after the step: the claim range is 2-6 s.
# * Settling band as in E1: 10 % of the open-loop ZMP step, at least 0.002.
name: e2_platform_step
description: >-
  Platform tilt step of 0.02 rad (0.2 s ramp) at t = 1 s; closed loop (eq. 16) against its
  open-loop counterpart.
experiment: E2
paper_figure: 23
cases:
  - name: tilt_step
    description: 0.02 rad platform tilt step at 1 s (0.2 s cosine ramp).
    duration_s: 8.0
    closed_loop: true
    open_loop_counterpart: true
    controller: eq16
    disturbances:
      platform_steps:
        - {amplitude_rad: 0.02, start_time_s: 1.0, rise_time_s: 0.2}
    metrics:
      settling_band_fraction: 0.1
      settling_band_min: 0.002
