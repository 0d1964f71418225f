$schema: "https://json-schema.org/draft/2020-12/schema"
title: hapfid workflow configuration
description: Configuration of the hapfid workflow (config/config.yaml).
type: object
additionalProperties: false
properties:
  release:
    type: [string, "null"]
    description: Name of the release directory results/{release}/; null means the package version.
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
              items: {type: string, enum: [continuous, hybrid]}
              default: [continuous]
            marks:
              type: array
              description: Frequencies marked on every panel.
              items:
                type: string
                enum: [stiffness_bandwidth, damping_bandwidth, damper_pole, nyquist]
              default: []
required: [theory]
