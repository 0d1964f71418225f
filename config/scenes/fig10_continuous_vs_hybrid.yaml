name: fig10_continuous_vs_hybrid
description: >
  Paper Fig. 10: the continuous model (eq. 6) against the hybrid sampled-data model of the
  Appendix for a spring-damper K = 50 N/m, B = 1 N s/m, w0 = 125 rad/s (m = 100 g,
  b = 0.1 N s/m). We chose T = 10 ms so that the Nyquist frequency pi/T = 314 rad/s falls
  inside the plotted band and the departure above it is visible; t_d = 0.
device: {mass_kg: 0.1, damping_Ns_per_m: 0.1}
environment: {type: spring_damper, stiffness_N_per_m: 50.0, damping_Ns_per_m: 1.0}
render: {sample_period_s: 0.01}
effects:
  sampling: {}
  velocity_filter: {cutoff_rad_s: 125.0}
band: {omega_min_rad_s: 0.1, omega_max_rad_s: 3000.0}
