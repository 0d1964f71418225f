name: table1_spring_damper
description: >
  Paper Fig. 6 / Table 1: the closed-loop spring-damper display (eq. 6) whose optimal
  mass-damper-spring model over 0.1-1000 rad/s is the paper's linear-weight row (M = 249 g,
  B = 2.79 N s/m, K = 1053 N/m). The paper does not state this display. We kept the effects
  of its section-4 spring-damper figures (T = 1 ms sampling, first-order velocity filter at
  w0 = 1000 rad/s as in Fig. 5b, no external delay) and the device damping of Figs. 3-5
  (b = 0.1 N s/m), solved for m, B and K so that the linear row is reproduced exactly
  (hapfid.table1.match_linear_row: m = 0.25295 kg, B = 3.2669 N s/m, K = 1049.77 N/m) and
  rounded to three figures. The search over other cut-offs and delays, and the sensitivity of
  the fit to every parameter, are results/{release}/table1_search and table1_sensitivity.
device: {mass_kg: 0.253, damping_Ns_per_m: 0.1}
environment: {type: spring_damper, stiffness_N_per_m: 1050.0, damping_Ns_per_m: 3.27}
render: {sample_period_s: 0.001}
effects:
  sampling: {}
  velocity_filter: {cutoff_rad_s: 1000.0}
  delay: {delay_s: 0.0}
band: {omega_min_rad_s: 0.1, omega_max_rad_s: 1000.0}
