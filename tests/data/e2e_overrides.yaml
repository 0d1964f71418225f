# Deep-merged over config/config.yaml by tests/test_workflow_e2e.py: the real workflow on a small
# config. Each stage shrinks its own section here (fewer points, shorter captures, fewer seeds).
release: e2e
theory:
  n_points: 200
