"""One capture run from a scene file: simulated now, from a device through :mod:`.link`."""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np

from ..provenance import provenance_record
from ..scene import Scene, load_scene
from ..simulation import simulate
from .layout import CAPTURE_DIR, capture_files, capture_plan
from .logs import Capture, write_capture

__all__ = [
    # CAPTURE_DIR, capture_files, capture_plan: from .layout, kept importable from here
    "CAPTURE_DIR", "capture_files", "capture_plan", "run_seed", "simulate_run",
]


def run_seed(scene: Scene, run: int) -> int:
    """Seed of run ``run`` of a scene: drawn from its ``excitation.seed``, name and run number.

    The three enter one :class:`numpy.random.SeedSequence` (the name as its CRC-32), so every
    condition (a variant has its own name) and every run draws an independent stream, even
    where variants share ``excitation.seed`` (a seed plus the run number gave every variant's
    run 0 the same noise, and run 1 of one scene the noise of run 0 of the next seed); each
    run stays reproducible one by one.

    Parameters
    ----------
    scene : Scene
        The scene or variant (its ``name`` and ``excitation.seed``).
    run : int
        Run number (0, 1, ...).

    Returns
    -------
    int
        A seed in ``[0, 2**31)``.

    """
    entropy = [int(scene.excitation["seed"]), zlib.crc32(scene.name.encode()), int(run)]
    return int(np.random.SeedSequence(entropy).generate_state(1, np.uint32)[0] >> 1)


def simulate_run(
    scene_file: str | Path,
    scene_name: str,
    run: int,
    path: str | Path,
    *,
    rule: str = "hapfid capture --simulate",
    duration_s: float | None = None,
) -> Capture:
    """Simulate run ``run`` of the scene (or variant) ``scene_name`` into ``path``.

    Parameters
    ----------
    scene_file : str or Path
        The scene YAML.
    scene_name : str
        The scene's name or a variant's ``"{name}-{id}"``.
    run : int
        Run number (sets the seed, see :func:`run_seed`).
    path : str or Path
        The capture to write; it must not exist (captures are never overwritten).
    rule : str
        What made it, for the provenance record.
    duration_s : float, optional
        Run length (default: the scene's).

    Returns
    -------
    Capture
        The simulated run as written (``source: simulator`` in its metadata).

    """
    scene = load_scene(scene_file).variant(scene_name)
    seed = run_seed(scene, run)
    capture = simulate(scene, duration_s, seed=seed, run=run)
    record = provenance_record(
        rule=rule,
        inputs={"scene": str(scene_file)},
        params={"scene": scene_name, "run": run, "seed": seed, "duration_s": duration_s},
    )
    record.pop("created")  # a simulated run is the same bytes whenever it is made
    write_capture(capture, path, provenance=record)
    return capture
