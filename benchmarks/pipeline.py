"""Whole-pipeline timings against Snakemake's own floor (issue 14).

In one process, on copies of the tree in a temporary directory (never the real results/):

* ``floor``: the no-op run of a one-rule Snakemake workflow (parse + DAG + "nothing to do");
* ``cold``: the full reproduction from an empty results/ and no captures;
* ``noop``: the same tree again, nothing to do;
* ``new_capture``: one device capture dropped into data/captures/{scene}/ (a copy of a
  simulated run of the Fig. 7 t_d = 5 ms condition): its dependents only are rebuilt.

Every time is the median over ``--repeat`` runs (cold: one run) and is reported with its ratio
to the floor measured here, in the same process. Writes results/benchmarks/pipeline.csv.

    .venv/bin/python -m benchmarks.pipeline            # the paper's config (~1 min cold)
    .venv/bin/python -m benchmarks.pipeline --quick    # tests/data/e2e_overrides.yaml
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

try:  # python -m benchmarks.NAME, or python benchmarks/NAME.py
    from benchmarks._common import copy_workflow, write_csv
except ImportError:  # pragma: no cover
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from benchmarks._common import copy_workflow, write_csv

__all__ = ["main", "snakemake_floor", "time_run"]

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = Path(sys.executable).with_name("snakemake")


def time_run(tree: Path, *args: str) -> tuple[float, int, str, float]:
    """Wall time of one ``snakemake`` run in ``tree``, its number of jobs and its output.

    The CPU time (user + system of the run and all its jobs) is returned too: on a shared
    machine it moves far less with the load than the wall time.

    Parameters
    ----------
    tree : Path
        The workflow directory.
    *args : str
        Extra command-line arguments.

    Returns
    -------
    tuple
        ``(seconds, jobs run, stdout + stderr, cpu seconds)``; raises if the run fails.
    """
    env = {**os.environ, "SOURCE_DATE_EPOCH": "0"}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    # --cores 2 explicitly: an older tree's profile may not be found (issue 10)
    res = subprocess.run([str(SNAKEMAKE), "--cores", "2", *args], cwd=tree,
                         capture_output=True, text=True, env=env, timeout=3600)
    seconds = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    text = res.stdout + res.stderr
    if res.returncode != 0:
        raise RuntimeError(f"snakemake {' '.join(args)} failed in {tree}:\n{text[-3000:]}")
    done = re.findall(r"(\d+) of (\d+) steps", text)
    return seconds, int(done[-1][1]) if done else 0, text, cpu


def snakemake_floor(work: Path, repeat: int) -> tuple[float, float]:
    """Median no-op wall and CPU time of a one-rule workflow (Snakemake doing nothing)."""
    floor = work / "floor"
    floor.mkdir()
    rule = 'rule all:\n    output: "a.txt"\n    shell: "touch {output}"\n'
    (floor / "Snakefile").write_text(rule)
    time_run(floor)
    runs = [time_run(floor) for _ in range(repeat)]
    return statistics.median(r[0] for r in runs), statistics.median(r[3] for r in runs)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and write results/benchmarks/pipeline.csv.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (``--quick``, ``--repeat N``, ``--out FILE``).

    Returns
    -------
    int
        0.
    """
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true",
                        help="the tests' small config (tests/data/e2e_overrides.yaml)")
    parser.add_argument("--repeat", type=int, default=3, help="runs per no-op median")
    parser.add_argument("--out", type=Path, default=None,
                        help="CSV to write (default results/benchmarks/pipeline.csv, "
                             "pipeline_quick.csv with --quick)")
    parser.add_argument("--tree", type=Path, default=ROOT,
                        help="workflow tree to measure (e.g. an older checkout: before/after)")
    parser.add_argument("--keep", type=Path, default=None,
                        help="copy the cold run's results/ and data/ here (to compare releases)")
    args = parser.parse_args(argv)
    if args.out is None:
        args.out = ROOT / "results/benchmarks" / f"pipeline{'_quick' if args.quick else ''}.csv"
    import yaml

    overrides = (yaml.safe_load((ROOT / "tests/data/e2e_overrides.yaml").read_text())
                 if args.quick else None)
    rows = []
    with tempfile.TemporaryDirectory(prefix="hapfid-pipeline-") as tmp:
        work = Path(tmp)
        floor, floor_cpu = snakemake_floor(work, args.repeat)
        rows.append({"measurement": "floor (one-rule no-op)", "seconds": floor,
                     "cpu_s": floor_cpu, "jobs": 0})
        tree = copy_workflow(work / "tree", overrides, args.tree)
        cold, jobs, _, cpu = time_run(tree)
        if args.keep is not None:
            for name in ("results", "data", ".snakemake/log"):
                shutil.copytree(tree / name, args.keep / name, dirs_exist_ok=True)
        rows.append({"measurement": "cold full reproduction", "seconds": cold, "cpu_s": cpu,
                     "jobs": jobs})
        noops = [time_run(tree) for _ in range(args.repeat)]
        rows.append({"measurement": "no-op", "seconds": statistics.median(r[0] for r in noops),
                     "cpu_s": statistics.median(r[3] for r in noops), "jobs": 0})
        folder = next((tree / "data/captures").glob("fig07_*-td05ms"))
        shutil.copy(folder / "sim0.parquet", folder / "device0.parquet")
        # the release is sealed: the new capture goes into a new release (decision 0023)
        seconds, jobs, _, cpu = time_run(tree, "--config", "release=with-new-capture")
        rows.append({"measurement": "one new capture", "seconds": seconds, "cpu_s": cpu,
                     "jobs": jobs})
    for row in rows:
        row["ratio_to_floor"] = row["seconds"] / floor
        row["cpu_ratio_to_floor"] = row["cpu_s"] / floor_cpu
        row["config"] = "e2e_overrides" if args.quick else "config/config.yaml"
        row["cores"] = 2
        row["tree"] = "this" if args.tree == ROOT else str(args.tree)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_csv(args.out, rows)
    for row in rows:
        print(f"{row['measurement']:<26} {row['seconds']:7.2f} s  {row['ratio_to_floor']:6.2f}x "
              f"floor  cpu {row['cpu_s']:7.2f} s {row['cpu_ratio_to_floor']:6.2f}x  "
              f"({row['jobs']} jobs)")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
