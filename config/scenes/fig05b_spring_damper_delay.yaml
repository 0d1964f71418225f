name: fig05b_spring_damper_delay
description: >
  Paper Fig. 5b: a virtual spring-damper K = 50 N/m, B = 1 N s/m with w0 = 1000 rad/s
  (m = 100 g, b = 0.1 N s/m, T = 1 ms) for several external delays; we chose t_d = 0, 5, 10 and
  15 ms, all inside the stability boundary K (T/2 + t_d) < b + B (t_d < 21.5 ms).
device: {mass_kg: 0.1, damping_Ns_per_m: 0.1}
environment: {type: spring_damper, stiffness_N_per_m: 50.0, damping_Ns_per_m: 1.0}
render: {sample_period_s: 0.001}
effects:
  sampling: {}
  velocity_filter: {cutoff_rad_s: 1000.0}
  delay: {delay_s: 0.0}
band: {omega_min_rad_s: 0.1, omega_max_rad_s: 1000.0}
variants:
  - {label: "t_d = 0 ms", set: {effects.delay.delay_s: 0.0}}
  - {label: "t_d = 5 ms", set: {effects.delay.delay_s: 0.005}}
  - {label: "t_d = 10 ms", set: {effects.delay.delay_s: 0.010}}
  - {label: "t_d = 15 ms", set: {effects.delay.delay_s: 0.015}}
