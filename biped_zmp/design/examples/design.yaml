# An example of the design choices of biped-zmp design --config (DesignConfig fields,
# docs/measured_design.md); every field left out keeps the paper's value.
band_rad_s: [0.1, 30]     # nominal fit band [rad/s] (Caballero et al. 2004, sec. 7.1)
nominal: rigid            # eq. 9's rigid numerator over its four far poles
cover_order: 4            # order of W_G (eq. 10)
reduced_order: 6          # order of the regulator that runs (eq. 16)
gamma_margin: 1.01        # synthesis at 1.01 gamma_opt
sample_period_s: 9e-4     # 0.9 ms (sec. 8)
discretization: tustin
weights:
  peak_sensitivity: 2.0   # M_t (eq. 13)
  bandwidth_rad_s: 4.0    # w_b [rad/s] (eq. 13)
