$schema: "https://json-schema.org/draft/2020-12/schema"
title: hapfid workflow configuration
description: Configuration of the hapfid workflow (config/config.yaml).
type: object
additionalProperties: false
properties:
  release:
    type: [string, "null"]
    pattern: "^[A-Za-z0-9][A-Za-z0-9._+-]{0,63}$"
    description: >
      Name of the release directory results/{release}/ (one folder name: no '/', no '..';
      not build, displays or benchmarks); null means the package version. The workflow builds
      in results/build/ and seals the build as this release; a sealed release is never
      written again (decision 0023).
    default: null
  theory:
    type: object
    description: Rendered-dynamics figures (paper sections 2-4 and the Appendix).
    default: {}
    additionalProperties: false
    properties:
      n_points:
        type: integer
        minimum: 10
        description: Number of log-spaced frequencies in each theory figure.
        default: 2000
      figures:
        type: object
        description: Figure name (named after the paper, e.g. fig03_spring) -> what it draws.
        default: {}
        additionalProperties:
          type: object
          additionalProperties: false
          required: [scene]
          properties:
            scene:
              type: string
              description: Scene file whose variants are the figure's curves.
            models:
              type: array
              description: Impedance models drawn for every variant.
              items: {type: string, enum: [continuous, hybrid, hybrid_fundamental]}
              default: [continuous]
            marks:
              type: array
              description: Frequencies marked on every panel.
              items:
                type: string
                enum: [stiffness_bandwidth, damping_bandwidth, damper_pole, nyquist]
              default: []
  diagrams:
    type: object
    description: Block-diagram figures (Figs. 1b, 9) -> the scene drawn and the model.
    default: {}
    additionalProperties:
      type: object
      additionalProperties: false
      required: [scene]
      properties:
        scene:
          type: string
          description: Scene file whose effects are drawn.
          default: config/scenes/fig05b_spring_damper_delay.yaml
        model:
          type: string
          enum: [continuous, hybrid]
          description: Continuous (Fig. 1b) or hybrid sampled (Fig. 9) diagram.
          default: continuous
  sweeps:
    type: object
    description: >
      Parameter sweeps for scale-out: sweep name -> base scene, grid of dotted scene paths to
      values, chunk size (scenes per job) and characterization settings.
    default: {}
    additionalProperties:
      type: object
      additionalProperties: false
      required: [scene, grid]
      properties:
        scene:
          type: string
          description: Base scene file every grid point modifies.
          default: config/scenes/fig05b_spring_damper_delay.yaml
        grid:
          type: object
          description: Dotted scene path -> list of values; the sweep is their Cartesian product.
          default: {}
          additionalProperties: {type: array, minItems: 1}
        chunk_size:
          type: integer
          minimum: 1
          description: Scenes per job (one cluster job each).
          default: 24
        band_rad_s:
          type: array
          items: {type: number, exclusiveMinimum: 0}
          minItems: 2
          maxItems: 2
          description: Characterization band in rad/s.
          default: [0.6283185307179586, 157.07963267948966]
        n_points:
          type: integer
          minimum: 2
          description: Characterization grid size.
          default: 200
        weight:
          type: string
          enum: [linear, log]
          description: ADE weighting.
          default: linear
  perception:
    type: object
    description: >
      Perceived dynamics (paper section 6.3): trial data or synthetic participants, the
      statistics of Table 2 and the Fig. 8 perceived layer.
    default: {}
    additionalProperties: false
    properties:
      trials_dir:
        type: string
        description: >
          Directory of real trial files (*.csv, *.parquet; workflow/schemas/
          perception_trials.schema.yaml); when it holds any, they are analysed instead of
          the synthetic participants.
        default: data/perception
      participants:
        type: integer
        minimum: 2
        description: Number of synthetic participants (the paper's 16).
        default: 16
      trials_per_level:
        type: integer
        minimum: 2
        multipleOf: 2
        description: Trials per participant and level, half from each start extreme.
        default: 2
      seed:
        type: integer
        minimum: 0
        description: Seed of the synthetic participants' random draws.
        default: 2015
      start_bias_steps:
        type: number
        minimum: 0
        description: >
          Adjustment steps by which a setting stops short on the side of its start extreme
          (below the match from the low start, above it from the high start).
        default: 0.5
      confidence_level:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        description: Confidence level of the regression parameter intervals in Table 2.
        default: 0.95
      sigmoid_x:
        enum: [log10_hz, hz]
        description: >
          Regressor of the cut-off sigmoid: log10 of the cut-off in Hz (log10_hz) or the
          cut-off in Hz (hz, the scale the paper's printed f_bar and B_slope imply).
        default: log10_hz
      experiments:
        type: object
        description: Perceptual model of each experiment (Weber fraction, bias, tunable range).
        default: {}
        additionalProperties: false
        properties:
          delay_stiffness:
            type: object
            description: Delay -> perceived stiffness (Fig. 8a).
            default: {}
            additionalProperties: false
            properties:
              weber_fraction:
                type: number
                exclusiveMinimum: 0
                description: Standard deviation of a setting as a fraction of the matched value.
                default: 0.039
              participant_bias_sd_fraction:
                type: number
                minimum: 0
                description: Standard deviation of a participant's bias, a fraction of the value.
                default: 0.05
              step:
                type: number
                exclusiveMinimum: 0
                description: Adjustment increment of the tunable environment, in unit.
                default: 5.0
              start_low:
                type: number
                minimum: 0
                description: Low start extreme (and lower end of the tunable range), in unit.
                default: 5.0
              start_high:
                type: number
                exclusiveMinimum: 0
                description: High start extreme (and upper end of the tunable range), in unit.
                default: 150.0
              unit:
                enum: [N/m, Ns/m]
                description: Unit of the adjusted quantity (N/m for stiffness, Ns/m for damping).
                default: N/m
          delay_damping:
            type: object
            description: Delay -> perceived damping (Fig. 8b).
            default: {}
            additionalProperties: false
            properties:
              weber_fraction:
                type: number
                exclusiveMinimum: 0
                description: Standard deviation of a setting as a fraction of the matched value.
                default: 0.147
              participant_bias_sd_fraction:
                type: number
                minimum: 0
                description: Standard deviation of a participant's bias, a fraction of the value.
                default: 0.15
              step:
                type: number
                exclusiveMinimum: 0
                description: Adjustment increment of the tunable environment, in unit.
                default: 0.25
              start_low:
                type: number
                minimum: 0
                description: Low start extreme (and lower end of the tunable range), in unit.
                default: 0.0
              start_high:
                type: number
                exclusiveMinimum: 0
                description: High start extreme (and upper end of the tunable range), in unit.
                default: 3.0
              unit:
                enum: [N/m, Ns/m]
                description: Unit of the adjusted quantity (N/m for stiffness, Ns/m for damping).
                default: Ns/m
          cutoff_damping:
            type: object
            description: Velocity-filter cut-off -> perceived damping (Fig. 8c).
            default: {}
            additionalProperties: false
            properties:
              weber_fraction:
                type: number
                exclusiveMinimum: 0
                description: Standard deviation of a setting as a fraction of the matched value.
                default: 0.147
              participant_bias_sd_fraction:
                type: number
                minimum: 0
                description: Standard deviation of a participant's bias, a fraction of the value.
                default: 0.15
              step:
                type: number
                exclusiveMinimum: 0
                description: Adjustment increment of the tunable environment, in unit.
                default: 0.25
              start_low:
                type: number
                minimum: 0
                description: Low start extreme (and lower end of the tunable range), in unit.
                default: 0.0
              start_high:
                type: number
                exclusiveMinimum: 0
                description: High start extreme (and upper end of the tunable range), in unit.
                default: 3.0
              unit:
                enum: [N/m, Ns/m]
                description: Unit of the adjusted quantity (N/m for stiffness, Ns/m for damping).
                default: Ns/m
  displays:
    type: object
    description: >
      Your own displays (docs/your-own-display.md), outside the paper's release: theory,
      characterization and margin of each scene, estimates of the captures in
      data/captures/{scene}/, all under results/displays/{scene}/ (`snakemake displays`).
    default: {}
    additionalProperties: false
    properties:
      scenes:
        type: array
        description: >
          Scene files (YAML) of your displays: absolute, or relative to the project root (the
          workflow's working directory); each is validated as `hapfid margin FILE` does.
        items: {type: string}
        default: []
      models:
        type: array
        description: Impedance models drawn in each display's theory figure.
        items: {type: string, enum: [continuous, hybrid]}
        default: [continuous, hybrid]
      n_points:
        type: integer
        minimum: 10
        description: Frequencies of the theory figure's log-spaced grid.
        default: 2000
      characterize:
        type: object
        description: Settings of the MBK characterization (hapfid characterize).
        default: {}
        additionalProperties: false
        properties:
          weight:
            type: string
            enum: [per_decade, linear, log]
            description: ADE weighting function W(w).
            default: per_decade
          n_points:
            type: integer
            minimum: 2
            description: Log-spaced grid points of the fit.
            default: 2000
          model:
            type: string
            enum: [continuous, hybrid]
            description: Impedance model characterized.
            default: continuous
          band_rad_s:
            type: [array, "null"]
            description: Characterization band in rad/s; null means the scene's band.
            items: {type: number, exclusiveMinimum: 0}
            minItems: 2
            maxItems: 2
            default: null
  device:
    type: object
    description: >
      Hardware capture (`snakemake capture_device`, never part of a plain run): the on-device
      excitation of each listed scene variant, recorded from the device on `port` into
      data/captures/{variant}/dev0.parquet .. dev{runs-1}.parquet (a capture already there is
      kept). No port, or no device answering: one line, nothing written, the simulated runs
      stand.
    default: {}
    additionalProperties: false
    properties:
      port:
        type: [string, "null"]
        description: Serial port or pyserial URL of the device (e.g. /dev/ttyACM0); null for none.
        default: null
      baudrate:
        type: integer
        minimum: 1
        description: Line rate in baud (the Hapkit sketch uses 500000; native USB ignores it).
        default: 921600
      runs:
        type: integer
        minimum: 0
        description: Device runs per scene variant (dev0 .. dev{runs-1}), unless an entry gives its own.
        default: 1
      silent_timeout_s:
        type: number
        exclusiveMinimum: 0
        description: >
          Seconds without a byte after which the device counts as silent (long enough for a
          board that resets when the port opens).
        default: 3.0
      scenes:
        type: array
        description: >
          The scene variants the device renders, one per entry (a device renders the one its
          firmware was built for: scene_config.h); each needs a sine or chirp excitation.
        default: []
        items:
          type: object
          additionalProperties: false
          required: [scene]
          properties:
            scene:
              type: string
              description: Scene file (any path).
              default: ""
            variant:
              type: [string, "null"]
              description: The variant's id or name; required when the scene has several.
              default: null
            runs:
              type: [integer, "null"]
              minimum: 0
              description: Device runs of this variant; null means device.runs.
              default: null
  atlas:
    type: object
    description: >
      The accuracy atlas of the paper's display (workflow/rules/atlas.smk, docs/atlas.md):
      the characterized model over a K x B grid at each delay.
    default: {}
    additionalProperties: false
    properties:
      scene:
        type: string
        description: Scene file whose device and effects are mapped.
        default: config/scenes/fig08b_delay_damping.yaml
      stiffness_N_per_m:
        type: array
        description: "[min, max, n] of the log-spaced stiffness grid in N/m (min > 0)."
        items: {type: number}
        minItems: 3
        maxItems: 3
        default: [5.0, 2000.0, 60]
      damping_Ns_per_m:
        type: array
        description: "[min, max, n] of the linear damping grid in N s/m."
        items: {type: number}
        minItems: 3
        maxItems: 3
        default: [0.0, 5.0, 51]
      delay_s:
        type: array
        description: External delays in s (whole samples), one map each.
        items: {type: number, minimum: 0}
        default: [0.0, 0.01, 0.02]
      chunks:
        type: integer
        minimum: 1
        description: >
          Jobs the map is split into (one atlas_chunk job each, e.g. a cluster array with the
          slurm profile); the chunk tables join to the same map, to rounding.
        default: 1
      n_points:
        type: integer
        minimum: 10
        description: Log-spaced grid points of each fit.
        default: 400
      weight:
        type: string
        enum: [per_decade, linear, log]
        description: ADE weighting function W(w).
        default: per_decade
      band_hz:
        type: array
        description: Characterization band in Hz.
        items: {type: number, exclusiveMinimum: 0}
        minItems: 2
        maxItems: 2
        default: [0.1, 25.0]
  capture:
    type: object
    description: >
      Capture stage (paper sections 6.1, 6.2): the scenes captured into
      data/captures/{scene}/, simulated when no device is attached.
    default: {}
    additionalProperties: false
    properties:
      scenes:
        type: array
        description: Scene files to capture (every variant of each) and simulated runs per variant.
        default: []
        items:
          type: object
          additionalProperties: false
          required: [scene]
          properties:
            scene:
              type: string
              description: Scene file (config/scenes/*.yaml).
              default: ""
            runs:
              type: integer
              minimum: 0
              description: Simulated runs per variant (files sim0.parquet, sim1.parquet, ...).
              default: 1
      pool_emulated:
        type: boolean
        description: >
          Read the device emulator's runs (emu<N>.parquet, capture.source emulator) as runs of
          their scene, beside the simulated and device runs. Off by default: an emulated run is
          the simulator sent over a serial link, never a device's data.
        default: false
  estimate:
    type: object
    description: Estimation from captures (sections 6.1, 6.2) -- Fig. 7, the open-loop table, Fig. 8 sysid.
    default: {}
    additionalProperties: false
    properties:
      frequency:
        type: object
        description: Settings of hapfid.estimate_impedance for every estimate.
        default: {}
        additionalProperties: false
        properties:
          method:
            type: string
            enum: [welch, h1, ratio, paper]
            description: >-
              Segment-averaged Hann H1 (welch), the smoothed single-record H1 (h1) or the
              paper's smoothed raw ratio (paper; ratio is its former name).
            default: welch
          motion:
            type: string
            enum: [position, velocity]
            description: Smooth F/X (position) or F/V (velocity).
            default: position
          align:
            type: string
            enum: [zoh, samples]
            description: Account for the zero-order hold of the force (zoh) or not.
            default: zoh
          window_points:
            type: integer
            minimum: 3
            description: Hamming smoothing window in DFT bins of methods h1 and paper (paper 200).
            default: 50
          segment_s:
            type: [number, "null"]
            exclusiveMinimum: 0
            description: Method welch - the longest segment in s (null - chosen from the capture).
            default: null
          min_coherence:
            type: number
            minimum: 0
            maximum: 1
            description: Coherence below which a frequency is not trusted.
            default: 0.9
      low_fraction:
        type: number
        exclusiveMinimum: 0
        description: In-band ES / low-frequency ED are means up to this fraction of sqrt(K/m).
        default: 0.2
      fig07:
        type: object
        description: Fig. 7 scene and which of its variants each panel draws.
        default: {}
        additionalProperties: false
        properties:
          scene:
            type: string
            description: Scene file of the Fig. 7 conditions (also listed under capture.scenes).
            default: config/scenes/fig07_spring_damper_delay.yaml
          panels:
            type: object
            description: Figure name -> variant ids drawn on it.
            default: {}
            additionalProperties:
              type: array
              items: {type: string}
      sysid:
        type: object
        description: Settings of hapfid.identify_mbk for the open-loop table and the Fig. 8 layer.
        default: {}
        additionalProperties: false
        properties:
          cutoff_hz:
            type: number
            exclusiveMinimum: 0
            description: Zero-phase low-pass cut-off in Hz on force and position.
            default: 20.0
          align:
            type: string
            enum: [zoh, samples]
            description: Half-sample alignment of the held force (zoh) or none.
            default: zoh
      open_loop_scene:
        type: string
        description: Scene (variant) name of the open-loop device runs (a capture scene).
        default: phantom_open_loop
      sec61_scene:
        type: string
        description: Scene file whose runs the sec. 6.1 estimator-choices table averages (a capture scene).
        default: config/scenes/sec61_estimator_choices.yaml
      accuracy:
        type: object
        description: What accuracy costs - computed errors against capture length, grid and tolerance.
        default: {}
        additionalProperties: false
        properties:
          lengths_s:
            type: array
            items: {type: number, exclusiveMinimum: 0}
            description: Capture lengths (s) at which each estimator's ES / ED error is computed.
            default: [10.0, 30.0, 60.0, 120.0]
          runs:
            type: integer
            minimum: 2
            description: Runs of the sec61 scene averaged per length.
            default: 8
          methods:
            type: array
            items: {type: string, enum: [welch, h1, ratio, paper]}
            description: Estimators compared.
            default: [welch, h1, paper]
          characterize:
            type: object
            description: MBK characterization accuracy against grid points and solver tolerance.
            default: {}
            additionalProperties: false
            properties:
              weights:
                type: array
                items: {type: string, enum: [linear, log, per_decade]}
                default: [linear, log]
                description: Weighting functions.
              n_points:
                type: array
                items: {type: integer, minimum: 10}
                default: [100, 300, 1000, 2000, 4000]
                description: Grid sizes compared.
              tols:
                type: array
                items: {type: number, exclusiveMinimum: 0}
                default: [1.0e-6, 1.0e-8, 1.0e-10]
                description: Solver tolerances compared.
              reference_n_points:
                type: integer
                minimum: 10
                default: 16000
                description: Grid size of the reference fit.
              reference_tol:
                type: number
                exclusiveMinimum: 0
                default: 1.0e-12
                description: Solver tolerance of the reference fit.
  characterize:
    type: object
    description: The mass-damper-spring characterization (section 5) shared by Table 1, Fig. 6 and Fig. 8.
    default: {}
    additionalProperties: false
    properties:
      n_points:
        type: integer
        minimum: 10
        description: Frequencies on each characterization grid.
        default: 2000
      spacing:
        type: string
        enum: [log, linear]
        description: Spacing of the characterization grid.
        default: log
      rule:
        type: string
        enum: [trapezoid, log_trapezoid]
        description: Integration rule of the ADE (hapfid.characterize.quadrature_weights).
        default: trapezoid
      model:
        type: string
        enum: [continuous, hybrid]
        description: Impedance model characterized (the paper uses the continuous eq. 6).
        default: continuous
      tol:
        type: number
        exclusiveMinimum: 0
        description: Solver gap and feasibility tolerance.
        default: 1.0e-10
      method:
        type: string
        enum: [auto, newton, cvxpy]
        description: >-
          MBK solver: auto (the certified Newton fit, cvxpy where a certificate fails), newton,
          or cvxpy (the reference). Decision 0073.
        default: auto
  table1:
    type: object
    description: Table 1 (section 5.4) -- optimal M, B, K for the linear and log weights.
    default: {}
    additionalProperties: false
    properties:
      scene:
        type: string
        description: Scene of the spring-damper display behind Table 1 and Fig. 6.
        default: config/scenes/table1_spring_damper.yaml
      band_rad_s:
        type: array
        description: Characterization band (w1, w2) in rad/s (paper 0.1-1000).
        items: {type: number, exclusiveMinimum: 0}
        minItems: 2
        maxItems: 2
        default: [0.1, 1000.0]
      search:
        type: object
        description: Families (cut-off x external delay) for which the linear row is matched.
        default: {}
        additionalProperties: false
        properties:
          cutoffs_rad_s:
            type: array
            description: Velocity-filter cut-offs in rad/s.
            items: {type: number, exclusiveMinimum: 0}
            default: [300.0, 1000.0, 3000.0]
          delays_s:
            type: array
            description: External delays in s (whole samples of the scene's T).
            items: {type: number, minimum: 0}
            default: [0.0, 0.001, 0.002, 0.005]
  fig06:
    type: object
    description: Fig. 6 (section 5.4) -- the display against three MBK models, ADE per band.
    default: {}
    additionalProperties: false
    properties:
      scene:
        type: string
        description: Scene of the display (the Table 1 scene).
        default: config/scenes/table1_spring_damper.yaml
      bands_rad_s:
        type: object
        description: Band name -> (w1, w2) in rad/s over which each model's ADE is given.
        default: {low: [0.1, 7.0], medium: [7.0, 210.0], high: [210.0, 1000.0], all: [0.1, 1000.0]}
        additionalProperties:
          type: array
          items: {type: number, exclusiveMinimum: 0}
          minItems: 2
          maxItems: 2
  fig08:
    type: object
    description: Fig. 8 -- characterized stiffness and damping against delay and cut-off.
    default: {}
    additionalProperties: false
    properties:
      scenes:
        type: object
        description: Panel (a, b, c) -> scene file whose variants are the conditions.
        default: {}
        additionalProperties: false
        properties:
          a:
            type: string
            description: Delay vs stiffness conditions.
            default: config/scenes/fig08a_delay_stiffness.yaml
          b:
            type: string
            description: Delay vs damping conditions.
            default: config/scenes/fig08b_delay_damping.yaml
          c:
            type: string
            description: Cut-off vs damping conditions.
            default: config/scenes/fig08c_cutoff_damping.yaml
      layers:
        type: array
        description: Layers drawn on the Fig. 8 axes (files fig08/fig08{panel}_{layer}.parquet).
        items: {type: string, enum: [theory, sysid, perceived]}
        default: [theory]
      characterize:
        type: object
        description: Band and weight of the theory layer's characterization.
        default: {}
        additionalProperties: false
        properties:
          band_hz:
            type: array
            description: Band (f1, f2) in Hz (the paper's chirp spanned 0.1-25 Hz).
            items: {type: number, exclusiveMinimum: 0}
            minItems: 2
            maxItems: 2
            default: [0.1, 25.0]
          weight:
            type: string
            enum: [linear, log, per_decade]
            description: Weighting function of the fit (eq. 9).
            default: linear
      sensitivity:
        type: object
        description: Band upper edges and weights over which the Fig. 8 claims are re-measured.
        default: {}
        additionalProperties: false
        properties:
          upper_hz:
            type: array
            description: Upper band edges in Hz (the lower edge is band_hz[0]).
            items: {type: number, exclusiveMinimum: 0}
            default: [1.0, 2.0, 5.0, 10.0, 25.0, 50.0]
          weights:
            type: array
            description: Weights compared.
            items: {type: string, enum: [linear, log, per_decade]}
            default: [linear, log, per_decade]
required: [theory]
