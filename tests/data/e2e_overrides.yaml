# Deep-merged over config/config.yaml (benchmarks._common.deep_merge; null removes a key) for the
# tests' shared workflow run: the real workflow on a small config. Each stage shrinks its own
# section here (fewer points, shorter captures, fewer seeds).
release: e2e
theory:
  n_points: 200
  # Every rule runs, not every figure (a null removes a key): the theory figures kept draw a
  # spring, a filtered damper-spring, the marks and the hybrid model; the delay variants of
  # Figs. 4 and 5 would add ~3 CPU-s each and no path.
  figures:
    fig04b_damper_delay: null
    fig05b_spring_damper_delay: null
sweeps:
  spring_damper_delay_grid:
    grid:
      environment.stiffness_N_per_m: [25.0, 75.0]
      environment.damping_Ns_per_m: [1.0]
      effects.delay.delay_s: [0.0, 0.010]
      effects.velocity_filter.cutoff_rad_s: [1000.0]
    chunk_size: 2
    n_points: 60
capture:
  scenes:
    - {scene: config/scenes/fig07_spring_damper_delay.yaml, runs: 1}
    - {scene: config/scenes/sec61_estimator_choices.yaml, runs: 2}
    - {scene: config/scenes/phantom_open_loop.yaml, runs: 2}
    - {scene: config/scenes/fig08a_delay_stiffness.yaml, runs: 1}
    - {scene: config/scenes/fig08b_delay_damping.yaml, runs: 1}
    - {scene: config/scenes/fig08c_cutoff_damping.yaml, runs: 1}
characterize:
  n_points: 300
fig08:
  sensitivity:
    upper_hz: [5.0, 25.0]
    weights: [linear, per_decade]
table1:
  search:
    cutoffs_rad_s: [3000.0]
    delays_s: [0.001]
estimate:
  accuracy:
    lengths_s: [30.0, 120.0]
    runs: 2
    methods: [welch, h1]
    characterize:
      weights: [linear]
      n_points: [100, 300]
      tols: [1.0e-6, 1.0e-10]
      reference_n_points: 1000
atlas:
  stiffness_N_per_m: [10.0, 500.0, 6]
  damping_Ns_per_m: [0.5, 3.0, 5]
  delay_s: [0.0, 0.01]
  n_points: 100
