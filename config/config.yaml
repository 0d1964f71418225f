# hapfid workflow configuration. Every key is described (with its default) in
# workflow/schemas/config.schema.yaml.

# The workflow builds in results/build/ and seals the build as results/{release}/; null means
# the installed package version. A sealed release (it has a MANIFEST) is never written again:
# after a change, set a new name here and only the changed jobs and the seal run
# (decision 0023).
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
      # hybrid: velocity as jw times the sampled position (poles at 2 pi n / T);
      # hybrid_fundamental: the exact continuous-force fundamental (theory/hybrid.py)
      models: [continuous, hybrid, hybrid_fundamental]
      marks: [stiffness_bandwidth, damping_bandwidth, nyquist]

# Block diagrams drawn from a scene (Fig. 1b: continuous model; Fig. 9: hybrid model).
diagrams:
  fig01b_block_diagram:
    scene: config/scenes/fig05b_spring_damper_delay.yaml
    model: continuous
  fig09_hybrid_block_diagram:
    scene: config/scenes/fig05b_spring_damper_delay.yaml
    model: hybrid

# Parameter sweeps (scale-out): each grid is expanded into one job per chunk of scenes; a cluster
# profile (profiles/slurm) sends the chunks to the cluster.
sweeps:
  spring_damper_delay_grid:
    scene: config/scenes/fig05b_spring_damper_delay.yaml
    grid:
      environment.stiffness_N_per_m: [25.0, 50.0, 75.0, 100.0]
      environment.damping_Ns_per_m: [0.5, 1.0, 2.0]
      effects.delay.delay_s: [0.0, 0.005, 0.010]
      effects.velocity_filter.cutoff_rad_s: [125.0, 1000.0]
    chunk_size: 24
    # the paper's chirp band, 0.1-25 Hz, in rad/s
    band_rad_s: [0.6283185307179586, 157.07963267948966]
    n_points: 200
    weight: linear

perception:
  # Trial files (*.csv, *.parquet) of a real study; when any are there they replace the
  # synthetic participants below (Table 2 and the Fig. 8 perceived layer, paper section 6.3).
  trials_dir: data/perception
  # Synthetic participants (hapfid.perception.synthetic documents the model; why this
  # model: docs/decisions/0018).
  participants: 16
  trials_per_level: 2
  seed: 2015
  start_bias_steps: 0.5
  # Statistics of Table 2 (slopes per ms: decision 0019; the rising sigmoid: 0020).
  confidence_level: 0.95
  # Regressor of the sigmoid: log10 of the cut-off in Hz, or hz (decision 0022).
  sigmoid_x: log10_hz
  experiments:
    delay_stiffness:
      weber_fraction: 0.039
      participant_bias_sd_fraction: 0.05
      step: 5.0
      start_low: 5.0
      start_high: 150.0
      unit: N/m
    delay_damping:
      weber_fraction: 0.147
      participant_bias_sd_fraction: 0.15
      step: 0.25
      start_low: 0.0
      start_high: 3.0
      unit: Ns/m
    cutoff_damping:
      weber_fraction: 0.147
      participant_bias_sd_fraction: 0.15
      step: 0.25
      start_low: 0.0
      start_high: 3.0
      unit: Ns/m

capture:
  # Scene files whose every variant is captured, with the number of simulated runs per
  # variant (used when no device is attached; see workflow/rules/capture.smk).
  scenes:
    # One run per Fig. 7 condition: the segment-averaged estimate's single-run sd of the
    # low-band ED is 0.3-0.5 % of b + B - K tau (docs/decisions/0051).
    - {scene: config/scenes/fig07_spring_damper_delay.yaml, runs: 1}
    # The sec. 6.1 table's runs: enough for its noisiest row (docs/decisions/0052).
    - {scene: config/scenes/sec61_estimator_choices.yaml, runs: 40}
    - {scene: config/scenes/phantom_open_loop.yaml, runs: 5}
    - {scene: config/scenes/fig08a_delay_stiffness.yaml, runs: 3}
    - {scene: config/scenes/fig08b_delay_damping.yaml, runs: 3}
    - {scene: config/scenes/fig08c_cutoff_damping.yaml, runs: 3}

estimate:
  # Frequency-domain estimate (section 6.1), passed to hapfid.estimate_impedance; the
  # defaults were chosen by benchmarks/estimate_cost.py (docs/decisions/0008-0010) and the
  # method by benchmarks/estimator_peer.py (docs/decisions/0050): segment-averaged Hann H1;
  # window_points is the smoothing of method h1 (the sec. 6.1 table compares it).
  frequency:
    method: welch
    motion: position
    align: zoh
    window_points: 50
    min_coherence: 0.9
  # "In-band" ES and "low-frequency" ED are means up to this fraction of w_s* = sqrt(K/m).
  low_fraction: 0.2
  fig07:
    scene: config/scenes/fig07_spring_damper_delay.yaml
    # Figure -> variant ids drawn on it.
    panels:
      fig07a_spring_damper: [td00ms]
      fig07b_spring_damper_delay: [td00ms, td05ms, td10ms]
  # Time-domain identification (section 6.2), passed to hapfid.identify_mbk.
  sysid:
    cutoff_hz: 20.0
    align: zoh
  # Scene (variant name) of the open-loop device runs.
  open_loop_scene: phantom_open_loop
  # Scene file whose runs the sec. 6.1 estimator-choices table averages.
  sec61_scene: config/scenes/sec61_estimator_choices.yaml
  # "What accuracy costs": computed errors only (timings go to results/benchmarks/).
  accuracy:
    # ES / ED error of each estimator against capture length, over the sec61 runs.
    lengths_s: [10.0, 30.0, 60.0, 120.0]
    runs: 8
    methods: [welch, h1, paper]
    # MBK characterization against grid points and solver tolerance (Table 1's scene).
    characterize:
      weights: [linear, log]
      n_points: [100, 300, 1000, 2000, 4000]
      tols: [1.0e-6, 1.0e-8, 1.0e-10]
      reference_n_points: 16000
      reference_tol: 1.0e-12

characterize:
  # The MBK characterization (section 5): grid, integration rule, impedance model, solver
  # tolerance. Defaults chosen by benchmarks/characterize_cost.py (docs/decisions/0014).
  n_points: 2000
  spacing: log
  rule: trapezoid
  model: continuous
  tol: 1.0e-10
  # The certified Newton fit, cvxpy where its certificate fails (docs/decisions/0073).
  method: auto

table1:
  scene: config/scenes/table1_spring_damper.yaml
  band_rad_s: [0.1, 1000.0]
  # Families searched for the Table 1 display: the linear row is matched for each.
  search:
    cutoffs_rad_s: [300.0, 1000.0, 3000.0]
    delays_s: [0.0, 0.001, 0.002, 0.005]

fig06:
  scene: config/scenes/table1_spring_damper.yaml
  # The paper's ADE bands (rad/s).
  bands_rad_s:
    low: [0.1, 7.0]
    medium: [7.0, 210.0]
    high: [210.0, 1000.0]
    all: [0.1, 1000.0]

fig08:
  scenes:
    a: config/scenes/fig08a_delay_stiffness.yaml
    b: config/scenes/fig08b_delay_damping.yaml
    c: config/scenes/fig08c_cutoff_damping.yaml
  # Layers drawn on the Fig. 8 axes (stages append theirs: sysid, perceived).
  layers: [theory, sysid, perceived]
  # Theory layer: optimal MBK over the paper's chirp band (section 6.2), weighted per decade
  # (W = 1/w): why, and what a linear weight would do, in docs/decisions/0017.
  characterize:
    band_hz: [0.1, 25.0]
    weight: per_decade
  # How the claims (damping slope vs -K, stiffness change) depend on band and weight.
  sensitivity:
    upper_hz: [1.0, 2.0, 5.0, 10.0, 25.0, 50.0]
    weights: [linear, log, per_decade]

# Hardware capture (docs/capturing-from-your-device.md): `snakemake capture_device` records the
# on-device excitation of each listed scene variant from the device on `port` into
# data/captures/{variant}/dev<N>.parquet, `runs` per variant (those already there are kept).
# Never part of a plain run: captures are inputs. With no port, or no device answering, it says
# so in one line and the simulated runs stand. E.g.
#   device: {port: /dev/ttyACM0, baudrate: 500000, scenes: [{scene: my_display.yaml}]}
device:
  port: null
  baudrate: 921600
  runs: 1
  silent_timeout_s: 3.0
  scenes: []

# Your own displays (docs/your-own-display.md): scene files (anywhere) whose theory figure,
# MBK characterization and stability margin `snakemake displays` writes under
# results/displays/{scene}/, with an estimate of every capture in data/captures/{scene}/.
# Never part of the paper's release (results/{release}/ and its MANIFEST are not touched).
displays:
  scenes: []
  models: [continuous, hybrid]
  n_points: 2000
  characterize:
    weight: per_decade
    n_points: 2000
    model: continuous
