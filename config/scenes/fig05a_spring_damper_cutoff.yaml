name: fig05a_spring_damper_cutoff
description: >
  Paper Fig. 5a: a virtual spring-damper K = 50 N/m, B = 1 N s/m (m = 100 g, b = 0.1 N s/m,
  T = 1 ms, no external delay) for several velocity-filter cut-offs; we chose w0 = 10, 100 and
  1000 rad/s.
device: {mass_kg: 0.1, damping_Ns_per_m: 0.1}
environment: {type: spring_damper, stiffness_N_per_m: 50.0, damping_Ns_per_m: 1.0}
render: {sample_period_s: 0.001}
effects:
  sampling: {}
  velocity_filter: {cutoff_rad_s: 1000.0}
band: {omega_min_rad_s: 0.1, omega_max_rad_s: 1000.0}
variants:
  - {label: "w0 = 10 rad/s", set: {effects.velocity_filter.cutoff_rad_s: 10.0}}
  - {label: "w0 = 100 rad/s", set: {effects.velocity_filter.cutoff_rad_s: 100.0}}
  - {label: "w0 = 1000 rad/s", set: {effects.velocity_filter.cutoff_rad_s: 1000.0}}
