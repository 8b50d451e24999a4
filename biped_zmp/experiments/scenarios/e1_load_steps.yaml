# E1 (paper section 8, Figs. 21-22): calibrated masses placed on and removed from the foot.
#
# Documented choices (not tuned to the claims):
# * Masses 0.5, 1 and 2 kg, the paper's.  "Front / rear of the foot": +0.09 m and -0.08 m
#   forward of the ankle (the foot edges are at +-0.10 m; the load cells at the edges).
#   Static open-loop ZMP shifts m x / (M + m) / 0.1 with M = 29.65 kg on the cells:
#   0.5 kg: +0.015 / -0.013, 1 kg: +0.029 / -0.026, 2 kg: +0.057 / -0.051.
# * Each run places the mass at t = 1 s and removes it at t = 5 s: two step events with 4 s
#   windows each (the claim range is 1-3 s, so a 4 s window can tell "slow" from "never").
# * Settling band (MetricSpec): 10 % of the open-loop ZMP step of the event (90 % of the
#   disturbance rejected), at least 0.002 (about 4x the closed-loop ripple of the measured
#   ZMP, 0.0005).
# * Logged at the inner loop's 0.9 ms so the phase portraits (Fig. 22) and the sliding-band
#   statistics see every controller sample (the loop chatters at 556 Hz).
# * Controller: the paper's printed eq. 16 (the cascade default), K_FF irrelevant (no ankle
#   motion).
# * Sliding counterpart (every case): the same closed loop with the sliding-mode law's
#   switching term K_s v(s) removed (k_s = 0, eq. 6), the linear E_RK k_l phi left; E1.sliding
#   compares the quasi-sliding band's attraction on every event against it (on the kernel).
# * The paper (sec. 8.1): "To enter a step disturbance to the ZMP it suffices to place or
#   withdraw single masses on the foot front/rear", from "a number of calibrated weights (0.5,
#   1, and 2 kg)"; "In both cases it can be seen that the controller has the capability to
#   restore the reference ZMP value in approximately 2 s".  It never says every mass was
#   corrected: the settling claim is read on the cases whose static shift lies inside the
#   trunk's static reach (biped_zmp.experiments.authority); the others are reported as
#   authority findings.  "the ZMP maximum error is always a lower amount of the value it
#   reaches in open loop" is read literally, on every case.
# * Placement (cases *_cos03, *_cos15): a hand sets a mass down over some tenths of a second;
#   the weight comes onto the foot along a half cosine over 0.3 s or 1.5 s (and leaves the
#   same way).  Settling is timed from the start of the placement.  Run for the masses inside
#   the reach: 0.5 kg front and 1 kg rear.
name: e1_load_steps
description: >-
  Masses of 0.5, 1 and 2 kg placed on the front (+0.09 m) or rear (-0.08 m) of the foot at
  t = 1 s and removed at t = 5 s; closed loop (eq. 16) against its open-loop counterpart.
experiment: E1
paper_figure: 21
cases:
  - &base
    name: m05_front
    description: 0.5 kg at the front of the foot, placed at 1 s, removed at 5 s.
    duration_s: 9.0
    closed_loop: true
    open_loop_counterpart: true
    sliding_counterpart: true
    controller: eq16
    log_period_s: 0.0009
    disturbances:
      foot_loads:
        - {mass_kg: 0.5, position_m: 0.09, place_time_s: 1.0, remove_time_s: 5.0}
    metrics:
      settling_band_fraction: 0.1
      settling_band_min: 0.002
  - <<: *base
    name: m05_rear
    description: 0.5 kg at the rear of the foot, placed at 1 s, removed at 5 s.
    disturbances:
      foot_loads:
        - {mass_kg: 0.5, position_m: -0.08, place_time_s: 1.0, remove_time_s: 5.0}
  - <<: *base
    name: m1_front
    description: 1 kg at the front of the foot, placed at 1 s, removed at 5 s.
    disturbances:
      foot_loads:
        - {mass_kg: 1.0, position_m: 0.09, place_time_s: 1.0, remove_time_s: 5.0}
  - <<: *base
    name: m1_rear
    description: 1 kg at the rear of the foot, placed at 1 s, removed at 5 s.
    disturbances:
      foot_loads:
        - {mass_kg: 1.0, position_m: -0.08, place_time_s: 1.0, remove_time_s: 5.0}
  - <<: *base
    name: m2_front
    description: 2 kg at the front of the foot, placed at 1 s, removed at 5 s.
    disturbances:
      foot_loads:
        - {mass_kg: 2.0, position_m: 0.09, place_time_s: 1.0, remove_time_s: 5.0}
  - <<: *base
    name: m2_rear
    description: 2 kg at the rear of the foot, placed at 1 s, removed at 5 s.
    disturbances:
      foot_loads:
        - {mass_kg: 2.0, position_m: -0.08, place_time_s: 1.0, remove_time_s: 5.0}
  - <<: *base
    name: m05_front_cos03
    description: 0.5 kg at the front, set down over 0.3 s (half cosine) at 1 s, lifted at 5 s.
    disturbances:
      foot_loads:
        - {mass_kg: 0.5, position_m: 0.09, place_time_s: 1.0, remove_time_s: 5.0,
           placement_s: 0.3, placement_shape: cosine}
  - <<: *base
    name: m05_front_cos15
    description: 0.5 kg at the front, set down over 1.5 s (half cosine) at 1 s, lifted at 5 s.
    disturbances:
      foot_loads:
        - {mass_kg: 0.5, position_m: 0.09, place_time_s: 1.0, remove_time_s: 5.0,
           placement_s: 1.5, placement_shape: cosine}
  - <<: *base
    name: m1_rear_cos03
    description: 1 kg at the rear, set down over 0.3 s (half cosine) at 1 s, lifted at 5 s.
    disturbances:
      foot_loads:
        - {mass_kg: 1.0, position_m: -0.08, place_time_s: 1.0, remove_time_s: 5.0,
           placement_s: 0.3, placement_shape: cosine}
  - <<: *base
    name: m1_rear_cos15
    description: 1 kg at the rear, set down over 1.5 s (half cosine) at 1 s, lifted at 5 s.
    disturbances:
      foot_loads:
        - {mass_kg: 1.0, position_m: -0.08, place_time_s: 1.0, remove_time_s: 5.0,
           placement_s: 1.5, placement_shape: cosine}
