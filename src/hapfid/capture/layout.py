"""Where captures live: ``{capture_dir}/{scene}/{run}.parquet``, and which names are whose.

The workflow simulates the runs it is configured for (``capture.scenes`` in
``config/config.yaml``) as ``sim{N}.parquet``; every other ``*.parquet`` in a scene's folder is
a capture dropped in from a device (``hapfid capture``, ``hapfid import``) and is read as one
more run. So that the two cannot collide, run names ``sim{N}`` are **reserved** for the
workflow: :func:`check_run_name` refuses them to every other writer, and the workflow writes
only the ``sim{N}`` files of its configured runs (and refuses to replace a file it did not make,
see ``workflow/rules/capture.smk``).

Runs of the device emulator (``hapfid capture --emulate``; ``capture.source: emulator``) are
named ``emu{N}``, and only they: the emulator's data are the simulator's sent over a serial
link, a test of the link, not a measurement. :func:`capture_files` and :func:`folder_captures`
leave them out unless asked (``capture.pool_emulated`` in the workflow's config), so an
emulated run is never counted as a device run.

This module needs only the standard library and PyYAML: the workflow imports it when the
Snakefile is parsed, so a no-op run does not pay for the simulator's imports.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from functools import cache
from pathlib import Path
from typing import Any

__all__ = [
    "CAPTURE_DIR",
    "EMULATED_RUN",
    "RESERVED_RUN",
    "capture_files",
    "capture_plan",
    "check_run_name",
    "folder_captures",
    "not_made_by_workflow",
    "scene_name",
    "simulated_file",
    "variant_names",
]

CAPTURE_DIR = "data/captures"
#: Run names the workflow's simulated runs use (``sim0``, ``sim1``, ...): no other writer may.
RESERVED_RUN = re.compile(r"sim\d+")
#: Run names of the device emulator's runs (``emu0``, ``emu1``, ...), and of nothing else.
EMULATED_RUN = re.compile(r"emu\d+")


def check_run_name(run: str, *, emulated: bool = False) -> str:
    """Return ``run`` if a capture may be called so, else raise ``ValueError``.

    Parameters
    ----------
    run : str
        The run name (file name without ``.parquet``).
    emulated : bool
        Whether the run comes from the device emulator: its name must then be ``emu{N}``,
        which no other run may have.

    Returns
    -------
    str
        ``run``, unchanged.

    Raises
    ------
    ValueError
        For a reserved name (``sim{N}``: the workflow's simulated runs; ``emu{N}``: the
        emulator's, for any other run), an emulated run not named ``emu{N}``, an empty name,
        or one with a path separator or a leading dot; the message says what to use instead.
    """
    if RESERVED_RUN.fullmatch(run):
        raise ValueError(
            f"run name {run!r} is reserved for the workflow's simulated runs (sim0, sim1, ...): "
            "give another --run, e.g. dev0 (the default picks the next free dev<N>)"
        )
    if emulated and not EMULATED_RUN.fullmatch(run):
        raise ValueError(
            f"run name {run!r}: an emulated run is named emu<N> (emu0, emu1, ...; the default "
            "picks the next free one), so that it is never taken for a device run"
        )
    if not emulated and EMULATED_RUN.fullmatch(run):
        raise ValueError(
            f"run name {run!r} is reserved for the device emulator's runs (emu0, emu1, ...): "
            "give another --run, e.g. dev0"
        )
    if not run or "/" in run or "\\" in run or run.startswith("."):
        raise ValueError(f"run name {run!r}: give a plain file name without '/' or leading '.'")
    return run


@cache
def _scene_yaml(path: str) -> tuple[str, tuple[str, ...]]:
    import yaml

    from .._yaml import safe_load

    try:
        data = safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"{path}: cannot read the scene file ({exc})") from exc
    if not isinstance(data, Mapping) or not isinstance(data.get("name"), str):
        raise ValueError(f"{path}: a scene file needs a top-level 'name' (see config/scenes/)")
    base = data["name"]
    specs = data.get("variants") or []
    names = tuple(f"{base}-{s['id']}" if isinstance(s, Mapping) and "id" in s else base
                  for s in specs) or (base,)
    return base, names


def scene_name(path: str | Path) -> str:
    """The ``name`` of a scene file, read without validating the scene.

    Parameters
    ----------
    path : str or Path
        A scene YAML file.

    Returns
    -------
    str
        Its ``name``.
    """
    return _scene_yaml(str(path))[0]


def variant_names(path: str | Path) -> list[str]:
    """Names of a scene file's variants (``"{name}-{id}"``), as ``Scene.variants`` gives them.

    Read from the YAML alone (no validation, no numpy): cheap enough for the Snakefile's
    parse. The scene itself is validated when a job loads it.

    Parameters
    ----------
    path : str or Path
        A scene YAML file.

    Returns
    -------
    list of str
        The variant names in file order; the scene's own name if it has no variants.
    """
    return list(_scene_yaml(str(path))[1])


def capture_plan(entries: Iterable[Mapping[str, Any]]) -> dict[str, tuple[str, int]]:
    """Variant scene name -> (scene file, simulated runs), for every variant of each entry.

    Parameters
    ----------
    entries : iterable of mapping
        The config's ``capture.scenes``: ``[{scene: FILE, runs: N}, ...]``.

    Returns
    -------
    dict
        ``{variant name: (scene file, runs)}`` in config order.

    Raises
    ------
    ValueError
        If two entries make the same variant name.
    """
    plan: dict[str, tuple[str, int]] = {}
    for entry in entries:
        for name in variant_names(entry["scene"]):
            if name in plan:
                raise ValueError(
                    f"{entry['scene']}: scene {name!r} is also made by "
                    f"{plan[name][0]}; give the variants distinct ids"
                )
            plan[name] = (str(entry["scene"]), int(entry.get("runs", 1)))
    return plan


def simulated_file(scene_name: str, run: int, capture_dir: str | Path = CAPTURE_DIR) -> str:
    """Path of the workflow's simulated run ``run`` of a scene: ``{dir}/{scene}/sim{run}.parquet``.

    Parameters
    ----------
    scene_name : str
        The (variant) scene name.
    run : int
        Run number.
    capture_dir : str or Path
        The capture directory.

    Returns
    -------
    str
        The path.
    """
    return str(Path(capture_dir, scene_name, f"sim{int(run)}.parquet"))


def folder_captures(
    scene_name: str, capture_dir: str | Path = CAPTURE_DIR, *, pool_emulated: bool = False
) -> list[str]:
    """Sorted ``*.parquet`` captures in ``{capture_dir}/{scene_name}/`` (none if no folder).

    Hidden files (a capture being staged) are not captures; emulated runs (``emu{N}``) are left
    out unless ``pool_emulated``.

    Parameters
    ----------
    scene_name : str
        The (variant) scene name.
    capture_dir : str or Path
        The capture directory (default ``data/captures``).
    pool_emulated : bool
        Count the device emulator's runs too.

    Returns
    -------
    list of str
        Sorted paths.
    """
    try:
        entries = list(Path(capture_dir, scene_name).iterdir())
    except FileNotFoundError:
        return []
    return sorted(
        str(p) for p in entries
        if p.suffix == ".parquet" and not p.name.startswith(".")
        and (pool_emulated or not EMULATED_RUN.fullmatch(p.stem))
    )


def capture_files(
    scene_name: str,
    plan: Mapping[str, tuple[str, int]],
    capture_dir: str | Path = CAPTURE_DIR,
    *,
    pool_emulated: bool = False,
) -> list[str]:
    """Sorted capture files of a scene: its configured simulated runs plus the device captures.

    A capture dropped into ``{capture_dir}/{scene_name}/`` (from a device) is thus an input
    of everything that reads the scene's captures, beside the simulated ``sim{run}`` files.
    A ``sim{N}.parquet`` beyond the configured runs is neither: it is left alone (it was made
    by an earlier configuration with more runs, or by hand) and not read. Nor is an emulated
    run (``emu{N}``) unless ``pool_emulated``.

    Parameters
    ----------
    scene_name : str
        The (variant) scene name.
    plan : mapping
        The capture plan, as returned by :func:`capture_plan`.
    capture_dir : str or Path
        The capture directory (default ``data/captures``).
    pool_emulated : bool
        Count the device emulator's runs (``emu{N}``) as runs of the scene too.

    Returns
    -------
    list of str
        Sorted paths.

    Raises
    ------
    ValueError
        If the scene is not in the plan (the message says where to add it).
    """
    if scene_name not in plan:
        raise ValueError(
            f"scene {scene_name!r} has no captures: list its scene file under capture.scenes "
            f"in config/config.yaml (known: {', '.join(sorted(plan))})"
        )
    simulated = {simulated_file(scene_name, run, capture_dir) for run in range(plan[scene_name][1])}
    devices = {
        p for p in folder_captures(scene_name, capture_dir, pool_emulated=pool_emulated)
        if not RESERVED_RUN.fullmatch(Path(p).stem)
    }
    return sorted(simulated | devices)


def not_made_by_workflow(paths: Iterable[str | Path]) -> list[str]:
    """The existing files among ``paths`` that the workflow's simulator did not write.

    The workflow calls this before it runs (Snakemake removes a job's outputs first): a
    device capture that carries a reserved name (made before ``hapfid capture`` refused
    ``sim<N>``, or copied in by hand) must not be replaced by a simulated run.

    Parameters
    ----------
    paths : iterable of str or Path
        Planned outputs of the capture rules.

    Returns
    -------
    list of str
        One line per foreign file: its path, its recorded source and what made it.
    """
    from ..provenance import read_parquet_provenance

    foreign = []
    for path in map(Path, paths):
        if not path.exists():
            continue
        try:
            record = read_parquet_provenance(path) or {}
        except Exception:  # unreadable: not the workflow's to replace either  # noqa: BLE001
            record = {}
        made_by = str(record.get("rule", ""))
        source = (record.get("capture") or {}).get("source")
        if not (made_by.startswith("capture_simulated") and source == "simulator"):
            foreign.append(f"{path} (source: {source or 'unknown'}, made by: {made_by or '?'})")
    return foreign
