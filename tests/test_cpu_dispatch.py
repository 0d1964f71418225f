"""A second CPU inside the suite: the numerical tests again under another kernel dispatch.

A result that flips with the kernel that runs is a defect (decision 0145): numpy picks its
SIMD kernels by the CPU's features and numba compiles for the host CPU, so a fresh clone on
another machine can take other rounding paths. The tests marked ``dispatch`` are run again,
in a subprocess, with numpy's AVX2-level kernels switched off (``NPY_DISABLE_CPU_FEATURES``)
and numba compiling for a generic x86-64 (``NUMBA_CPU_NAME``); only features the CPU has can
be switched off, and switching off one it lacks changes nothing. ``OPENBLAS_CORETYPE`` is left
alone: older OpenBLAS builds compute wrong results or crash under a forced core type.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: The other dispatch: numpy without its X86_V3 (AVX2, FMA3, ...) kernels, numba for generic.
DISPATCH = {"NPY_DISABLE_CPU_FEATURES": "X86_V3", "NUMBA_CPU_NAME": "generic"}


def _marked_modules() -> list[str]:
    """The test modules that mark a test ``dispatch`` (a text search: no import, no collect)."""
    return sorted(str(p) for p in (ROOT / "tests").glob("test_*.py")
                  if p.name != Path(__file__).name and "mark.dispatch" in p.read_text())


@pytest.mark.skipif(platform.machine().lower() not in ("x86_64", "amd64"),
                    reason="the other dispatch named here is x86-64's")
def test_the_numerical_tests_pass_under_another_cpu_dispatch():
    modules = _marked_modules()
    assert len(modules) >= 3
    env = os.environ | DISPATCH
    env.pop("PYTEST_XDIST_WORKER", None)
    run = subprocess.run(
        [sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-n", "0", "-q",
         "-m", "dispatch and not slow", *modules],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    tail = run.stdout[-4000:] + run.stderr[-2000:]
    assert run.returncode == 0, f"under {DISPATCH}:\n{tail}"
    assert " passed" in run.stdout and " failed" not in run.stdout, tail
