"""Shared benchmark helpers: timing, the output directory, CSV writing."""

from __future__ import annotations

import csv
import time
from collections.abc import Callable
from pathlib import Path

import hapfid

ROOT = Path(__file__).resolve().parents[1]


def output_dir(release: str | None = None) -> Path:
    """``results/{release}/benchmarks`` (release defaults to the package version)."""
    path = ROOT / "results" / (release or hapfid.__version__) / "benchmarks"
    path.mkdir(parents=True, exist_ok=True)
    return path


def best_time(func: Callable[[], object], repeat: int = 7, number: int = 1) -> float:
    """Best wall time of ``number`` calls over ``repeat`` repetitions, per call, in s."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(number):
            func()
        best = min(best, (time.perf_counter() - start) / number)
    return best


def write_csv(path: Path, rows: list[dict]) -> Path:
    """Write rows (dicts with the same keys) to ``path``."""
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return path
