"""Shared benchmark helpers: timing, the output directory, CSV writing, workflow copies."""

from __future__ import annotations

import csv
import os
import shutil
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: What a workflow copy needs (profiles/default gives it 2 cores and rerun-incomplete).
WORKFLOW_FILES = ("Snakefile", "workflow", "scripts", "config", "profiles")


def deep_merge(base: dict, over: dict) -> dict:
    """``over`` merged into ``base``, nested mappings key by key; a ``None`` removes the key."""
    out = dict(base)
    for key, value in over.items():
        if value is None:
            out.pop(key, None)
            continue
        both = isinstance(value, dict) and isinstance(out.get(key), dict)
        out[key] = deep_merge(out[key], value) if both else value
    return out


def copy_workflow(dest: Path, overrides: dict | None = None, source: Path = ROOT) -> Path:
    """Copy a workflow tree (no results, no captures) into ``dest``; the tests' and benchmarks'.

    Symbolic links (the schemas that point into ``src/``) are copied as the files they name.

    Parameters
    ----------
    dest : Path
        A directory (made if missing); ``data/captures`` and ``data/perception`` are made empty.
    overrides : dict, optional
        Deep-merged over ``config/config.yaml``.
    source : Path
        The tree to copy (default: this repository; e.g. an older checkout for before/after).
        Parts it does not have (an older tree without ``profiles``) are skipped.

    Returns
    -------
    Path
        ``dest``.
    """
    import yaml

    dest.mkdir(parents=True, exist_ok=True)
    for name in WORKFLOW_FILES:
        src = source / name
        if src.is_dir():
            shutil.copytree(src, dest / name)
        elif src.exists():
            shutil.copy(src, dest / name)
    (dest / "data" / "captures").mkdir(parents=True, exist_ok=True)
    (dest / "data" / "perception").mkdir(parents=True, exist_ok=True)
    if overrides:
        config = yaml.safe_load((dest / "config" / "config.yaml").read_text())
        (dest / "config" / "config.yaml").write_text(yaml.safe_dump(deep_merge(config, overrides)))
    return dest


def output_dir() -> Path:
    """``results/benchmarks``: compute-time results stay outside every release."""
    path = ROOT / "results" / "benchmarks"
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


#: Set ``HAPFID_BENCHMARK_SNAPSHOT=1`` to also copy every CSV a benchmark writes into
#: ``docs/data/benchmarks/``, the committed snapshot the docs may quote by tag (decision 0025).
SNAPSHOT_DIR = ROOT / "docs" / "data" / "benchmarks"


def write_csv(path: Path, rows: list[dict]) -> Path:
    """Write rows (dicts with the same keys) to ``path`` (and to the snapshot, if asked)."""
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    if os.environ.get("HAPFID_BENCHMARK_SNAPSHOT") == "1":
        SNAPSHOT_DIR.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(path, SNAPSHOT_DIR / path.name)
    return path
