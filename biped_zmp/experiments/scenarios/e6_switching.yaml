# E6 (paper section 10, Fig. 27): operating points outside the flat part of the SMART curve,
# with switching between the centre regulator C_red_C and the end regulator C_red_E.
#
# Documented choices:
# * The trunk starts 250 motor rad from its SMART centre (520 motor rad), where the trunk's
#   ZMP gain has fallen to about half its centre value (biped_zmp.design.chain.smart_gain_ratio):
#   outside the flat region, beyond the switching threshold (150 +- 10 motor rad).  The ZMP
#   reference is the static ZMP of that posture (zmp_reference: null), so the loop starts at
#   rest.
# * C_red_C = the printed eq. 16; C_red_E = eq. 16 divided by the SMART gain ratio at +250
#   motor rad (0.507; biped_zmp.design.chain.end_regulator, method scaled_centre), so the end
#   loop keeps the centre design's S and T; end_regulator_method: synthesis runs mixsyn with
#   the roll-off weight on the ratio-scaled plant instead.
# * 1 kg at the rear (-0.08 m) placed at t = 1 s pulls the ZMP back; the trunk must travel
#   toward the centre, into the centre region (a switch E -> C); removing it at t = 5 s sends
#   the trunk back out (C -> E).  9 s in all.
# * Case centre_only: the same with eq. 16 everywhere (no scheduling), for comparison.
# * The paper (sec. 10): "another regulator, synthesized in similar way, can be employed
#   (Figure 27) ... has been demonstrated to be very reliable in practice".  E6.reliable reads
#   "very reliable" as: stable, every event settles, ZMP inside the support.  E6.bumpless is
#   judged on every switch, none excluded, against its counterfactual (the same run with the
#   outgoing regulator kept on) in the 0.2 s after it at the 0.9 ms controller sample
#   (biped_zmp.experiments.bumpless; thresholds in docs/bumpless.md).  MetricSpec.jump_*
#   feed only the metrics' set-point jump table (reported, not judged).
name: e6_switching
description: >-
  Trunk at +250 motor rad (outside the flat SMART region); 1 kg at the rear at t = 1 s,
  removed at t = 5 s; centre/end regulator switching against the centre regulator alone.
experiment: E6
paper_figure: 27
cases:
  - &base
    name: scheduled
    description: eq. 16 at the centre, C_red_E at the ends, switching by trunk position.
    duration_s: 9.0
    closed_loop: true
    open_loop_counterpart: true
    controller: eq16+end
    log_period_s: 0.0009  # the controller's own sample: a switch's set-point step is seen as is
    end_region_offset_motor_rad: 250.0
    initial_trunk_offset_motor_rad: 250.0
    zmp_reference: null
    disturbances:
      foot_loads:
        - {mass_kg: 1.0, position_m: -0.08, place_time_s: 1.0, remove_time_s: 5.0}
  - <<: *base
    name: centre_only
    description: The same with eq. 16 everywhere (no scheduling).
    controller: eq16
