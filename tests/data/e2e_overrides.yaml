# Deep-merged over config/config.yaml by tests/test_workflow_e2e.py: the real workflow on a small
# config. Each stage shrinks its own section here (fewer points, shorter captures, fewer seeds).
release: e2e
theory:
  n_points: 200
sweeps:
  spring_damper_delay_grid:
    grid:
      environment.stiffness_N_per_m: [25.0, 75.0]
      environment.damping_Ns_per_m: [1.0]
      effects.delay.delay_s: [0.0, 0.010]
      effects.velocity_filter.cutoff_rad_s: [1000.0]
    chunk_size: 2
    n_points: 60
