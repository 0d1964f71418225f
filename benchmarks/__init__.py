"""Benchmarks: accuracy against compute time, reported as ratios to an in-process baseline."""
