name: fig04b_damper_delay
description: >
  Paper Fig. 4b: a virtual damper B = 1 N s/m with w0 = 1000 rad/s >> (b + B)/m (m = 100 g,
  b = 0.1 N s/m, T = 1 ms) for several external delays; we chose t_d = 0, 10, 20 and 30 ms.
device: {mass_kg: 0.1, damping_Ns_per_m: 0.1}
environment: {type: damper, damping_Ns_per_m: 1.0}
render: {sample_period_s: 0.001}
effects:
  sampling: {}
  velocity_filter: {cutoff_rad_s: 1000.0}
  delay: {delay_s: 0.0}
band: {omega_min_rad_s: 0.1, omega_max_rad_s: 1000.0}
variants:
  - {label: "t_d = 0 ms", set: {effects.delay.delay_s: 0.0}}
  - {label: "t_d = 10 ms", set: {effects.delay.delay_s: 0.010}}
  - {label: "t_d = 20 ms", set: {effects.delay.delay_s: 0.020}}
  - {label: "t_d = 30 ms", set: {effects.delay.delay_s: 0.030}}
