$schema: "https://json-schema.org/draft/2020-12/schema"
title: hapfid perception trial
description: >
  One method-of-adjustments trial of the perception study (paper section 6.3), i.e. one row of
  a CSV or parquet file in data/perception/. A participant matched a tunable virtual
  environment (no added delay, 150 Hz cut-off) to a test environment with the stated delay or
  cut-off; adjusted_value is the tunable's final setting. Every experiment's file set must be
  balanced: each participant has the same number of trials at every level.
type: object
additionalProperties: false
required: [participant, experiment, condition_value, condition_unit, start_extreme,
           adjusted_value, trial_order]
properties:
  participant:
    type: string
    minLength: 1
    description: Participant identifier (any non-empty text, e.g. P01), the same across files.
  experiment:
    enum: [delay_stiffness, delay_damping, cutoff_damping]
    description: >
      delay_stiffness (Fig. 8a), delay_damping (Fig. 8b) or cutoff_damping (Fig. 8c).
  condition_value:
    type: number
    minimum: 0
    description: >
      The test environment's external delay (delay_* experiments) or velocity-filter cut-off
      frequency (cutoff_damping), in condition_unit; must be one of the experiment's levels.
  condition_unit:
    enum: [s, ms, Hz]
    description: Unit of condition_value; s or ms for delays, Hz for cut-offs.
  start_extreme:
    enum: [low, high]
    description: Which extreme of its range the tunable environment started from.
  adjusted_value:
    type: number
    minimum: 0
    description: >
      The tunable's final setting: stiffness in N/m (delay_stiffness) or damping in Ns/m
      (delay_damping, cutoff_damping).
  trial_order:
    type: integer
    minimum: 1
    description: Position of the trial in the participant's sequence for this experiment (1, 2, ...).
  notes:
    type: string
    description: Optional free text (ignored by the analysis).
allOf:
  - if: {properties: {experiment: {enum: [delay_stiffness, delay_damping]}}, required: [experiment]}
    then: {properties: {condition_unit: {enum: [s, ms]}}}
  - if: {properties: {experiment: {const: cutoff_damping}}, required: [experiment]}
    then:
      properties:
        condition_unit: {const: Hz}
        condition_value: {exclusiveMinimum: 0}
