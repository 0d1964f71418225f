# hapfid workflow configuration. Every key is described (with its default) in
# workflow/schemas/config.schema.yaml.

# Results go to results/{release}/; null means the installed package version.
release: null

theory:
  # Points of the log-spaced frequency grid of every theory figure.
  n_points: 2000
  figures:
    fig03_spring:
      scene: config/scenes/fig03_spring.yaml
      models: [continuous]
      marks: [stiffness_bandwidth]
    fig04a_damper_cutoff:
      scene: config/scenes/fig04a_damper_cutoff.yaml
      models: [continuous]
      marks: [damping_bandwidth, damper_pole]
    fig04b_damper_delay:
      scene: config/scenes/fig04b_damper_delay.yaml
      models: [continuous]
      marks: [damping_bandwidth, damper_pole]
    fig05a_spring_damper_cutoff:
      scene: config/scenes/fig05a_spring_damper_cutoff.yaml
      models: [continuous]
      marks: [stiffness_bandwidth, damping_bandwidth]
    fig05b_spring_damper_delay:
      scene: config/scenes/fig05b_spring_damper_delay.yaml
      models: [continuous]
      marks: [stiffness_bandwidth, damping_bandwidth]
    fig10_continuous_vs_hybrid:
      scene: config/scenes/fig10_continuous_vs_hybrid.yaml
      models: [continuous, hybrid]
      marks: [stiffness_bandwidth, damping_bandwidth, nyquist]

capture:
  # Scene files whose every variant is captured, with the number of simulated runs per
  # variant (used when no device is attached; see workflow/rules/capture.smk).
  scenes:
    - {scene: config/scenes/fig07_spring_damper_delay.yaml, runs: 1}
    - {scene: config/scenes/phantom_open_loop.yaml, runs: 5}
