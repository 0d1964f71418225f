name: fig03_spring
description: >
  Paper Fig. 3: a virtual spring K = 10 N/m on the paper's generic device (m = 100 g,
  b = 0.1 N s/m, section 4), sampled at 1 kHz, for several external delays. The paper does not
  list its delays; we chose t_d = 0, 2, 5 and 8 ms, all inside the stability boundary
  K (T/2 + t_d) < b (t_d < 9.5 ms).
device: {mass_kg: 0.1, damping_Ns_per_m: 0.1}
environment: {type: spring, stiffness_N_per_m: 10.0}
render: {sample_period_s: 0.001}
effects:
  sampling: {}
  delay: {delay_s: 0.0}
band: {omega_min_rad_s: 0.1, omega_max_rad_s: 1000.0}
variants:
  - {label: "t_d = 0 ms", set: {effects.delay.delay_s: 0.0}}
  - {label: "t_d = 2 ms", set: {effects.delay.delay_s: 0.002}}
  - {label: "t_d = 5 ms", set: {effects.delay.delay_s: 0.005}}
  - {label: "t_d = 8 ms", set: {effects.delay.delay_s: 0.008}}
