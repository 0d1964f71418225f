"""The tests' release built four ways, compared: what "reproducible" means, measured.

On copies of the tree in a temporary directory, the workflow builds the tests' release
(``tests/data/e2e_overrides.yaml``) four times:

* ``default``, twice: the bytes of every file must be identical run to run on one machine;
* ``dispatch``: under another CPU dispatch (``NPY_DISABLE_CPU_FEATURES=X86_V3``,
  ``NUMBA_CPU_NAME=generic``): numpy's and numba's kernels for a CPU without AVX2;
* ``no-numba``: numba hidden (a stand-in package that refuses to import): the numpy MBK
  iteration and certificate, the stepwise simulation.

Each build is compared with the default one by ``hapfid diff`` at ``rtol = 0`` and at
``rtol = 1e-10``; the cells that move, with their largest relative change, are written to
``results/benchmarks/reproducibility.csv`` (the numbers docs/provenance.md quotes).

    .venv/bin/python -m benchmarks.reproducibility        # about 4 x 1.5 min on 2 cores
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

try:  # python -m benchmarks.NAME, or python benchmarks/NAME.py
    from benchmarks._common import copy_workflow, output_dir, write_csv
except ImportError:  # pragma: no cover
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from benchmarks._common import copy_workflow, output_dir, write_csv

from hapfid.release import diff_releases, read_manifest

__all__ = ["main"]

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = Path(sys.executable).with_name("snakemake")
DISPATCH = {"NPY_DISABLE_CPU_FEATURES": "X86_V3", "NUMBA_CPU_NAME": "generic"}
#: The tolerance every output meets across CPUs and paths (docs/provenance.md): MBK fits are
#: determined to their certificate's tolerance, and some quantities are rounding-level.
STATED = {"rtol": 1e-7, "atol": 1e-12}
RELEASE = "e2e"


def _no_numba(folder: Path) -> dict[str, str]:
    """Environment in which ``import numba`` fails (both compiled paths then step aside)."""
    package = folder / "numba"
    package.mkdir(parents=True, exist_ok=True)
    (package / "__init__.py").write_text(
        'raise ImportError("numba hidden by benchmarks.reproducibility")\n')
    path = os.environ.get("PYTHONPATH")
    return {"PYTHONPATH": str(folder) + (os.pathsep + path if path else "")}


def _build(work: Path, name: str, env: dict[str, str]) -> Path:
    overrides = yaml.safe_load((ROOT / "tests" / "data" / "e2e_overrides.yaml").read_text())
    tree = copy_workflow(work / name, overrides)
    run = subprocess.run([str(SNAKEMAKE), "--cores", "2", "--quiet", "rules"], cwd=tree,
                         env=os.environ | env, capture_output=True, text=True, timeout=3600)
    if run.returncode:
        raise RuntimeError(f"{name}: the workflow failed:\n{run.stderr[-3000:]}")
    return tree / "results" / RELEASE


def _largest_move(cells: list[tuple[int, str, str, str]]) -> tuple[float, str]:
    """The largest relative move among the cells and its column (inf: a text cell moved)."""
    worst, where = 0.0, ""
    for _, column, a, b in cells:
        try:
            fa, fb = float(a), float(b)
        except ValueError:
            return math.inf, f"{column}: {a} -> {b}"
        scale = max(abs(fa), abs(fb))
        move = abs(fa - fb) / scale if scale else 0.0
        if move > worst:
            worst, where = move, column
    return worst, where


def _rows(name: str, reference: Path, release: Path) -> list[dict]:
    a, b = read_manifest(reference), read_manifest(release)
    byte_equal = sum(a[k] == b.get(k) for k in a if not k.endswith(".prov.json"))
    exact, loose = diff_releases(reference, release), diff_releases(reference, release, 1e-10)
    stated = diff_releases(reference, release, **STATED)
    rows = [{"build": name, "file": "(all)", "files": len(a), "byte_identical": byte_equal,
             "content_changed_rtol0": len(exact.changed),
             "content_changed_rtol1e-10": len(loose.changed),
             "content_changed_stated": len(stated.changed), "largest_rel_move": "",
             "column": "", "cells_moved": ""}]
    for path in exact.changed:
        cells = exact.moved.get(path, [])
        move, column = _largest_move(cells) if cells else (math.nan, "pixels")
        rows.append({"build": name, "file": path, "files": 1, "byte_identical": 0,
                     "content_changed_rtol0": 1,
                     "content_changed_rtol1e-10": int(path in loose.changed),
                     "content_changed_stated": int(path in stated.changed),
                     "largest_rel_move": f"{move:.3g}", "column": column,
                     "cells_moved": len(cells)})
    return rows


def main(argv: list[str] | None = None) -> int:
    """Build the four releases and write the comparison table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=output_dir() / "reproducibility.csv")
    parser.add_argument("--keep", type=Path, help="build the trees here and keep them")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="hapfid-repro-") as tmp:
        work = args.keep or Path(tmp)
        builds = {
            "default": {},
            "default again": {},
            "dispatch": DISPATCH,
            "no-numba": _no_numba(work / "shadow"),
        }
        releases = {name: _build(work, name.replace(" ", "_"), env)
                    for name, env in builds.items()}
        rows = [row for name, release in releases.items() if name != "default"
                for row in _rows(name, releases["default"], release)]
    write_csv(args.out, rows)
    for row in rows:
        print(", ".join(f"{k}={v}" for k, v in row.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
