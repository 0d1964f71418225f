name: fig04a_damper_cutoff
description: >
  Paper Fig. 4a: a virtual damper B = 1 N s/m (m = 100 g, b = 0.1 N s/m, T = 1 ms, no external
  delay) for cut-offs below, near and above the damper pole (b + B)/m = 11 rad/s. The paper
  gives no values; we chose w0 = 1, 11 and 1000 rad/s.
device: {mass_kg: 0.1, damping_Ns_per_m: 0.1}
environment: {type: damper, damping_Ns_per_m: 1.0}
render: {sample_period_s: 0.001}
effects:
  sampling: {}
  velocity_filter: {cutoff_rad_s: 1000.0}
band: {omega_min_rad_s: 0.1, omega_max_rad_s: 1000.0}
variants:
  - {label: "w0 = 1 rad/s (<< (b+B)/m)", set: {effects.velocity_filter.cutoff_rad_s: 1.0}}
  - {label: "w0 = 11 rad/s (~ (b+B)/m)", set: {effects.velocity_filter.cutoff_rad_s: 11.0}}
  - {label: "w0 = 1000 rad/s (>> (b+B)/m)", set: {effects.velocity_filter.cutoff_rad_s: 1000.0}}
