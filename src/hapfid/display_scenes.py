"""The workflow's displays (``displays.scenes``), read through the scene door at parse time.

``snakemake displays`` writes ``results/displays/{display}/`` for every scene file listed under
``displays.scenes`` in ``config/config.yaml``, and estimates every capture in
``data/captures/{condition}/`` of one of its variants. The Snakefile needs those names when it
is parsed; :func:`display_door` reads them through the door every ``hapfid`` command uses
(:func:`hapfid.load_scene`: UTF-8 text, the strict YAML 1.2 loader, the scene schema, every
variant built), so a scene that ``hapfid margin`` would refuse is refused before any job starts,
with the command's message on the console. A display's earlier outputs are then left as they
were: no job of it ran. It also refuses what only a list of scenes can get wrong:

* the same file listed twice, or two files with the same ``name`` (one display would silently
  take the other's ``results/displays/{name}/``);
* two displays with a variant of the same name, or one scene naming two variants the same
  (their captures would share ``data/captures/{condition}/``).

Display and condition names are safe folder names: the scene schema's ``name`` and variant
``id`` patterns allow one path component only (no ``/``, not ``.`` or ``..``).

A relative path in ``displays.scenes`` is read from the workflow's working directory (the
project root, where the Snakefile is, unless ``snakemake --directory`` names another), like
every other path in ``config/config.yaml``; a leading ``~`` is expanded (decision 0175).
"""

from __future__ import annotations

import os
import sys
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from .display import DISPLAYS_DIR
from .exceptions import ConfigError, HapfidError, HapfidWarning
from .scene import Scene, load_scene
from .validation import bounded

__all__ = ["DisplayScenes", "display_door", "display_scenes"]


@dataclass(frozen=True)
class DisplayScenes:
    """The listed displays, as the workflow's ``displays`` rules use them.

    Attributes
    ----------
    scenes : dict of str to str
        Display name (the scene's ``name``) -> its scene file, in config order (the path as
        listed, ``~`` expanded).
    conditions : dict of str to str
        Condition (a variant's name, ``"{name}-{id}"``, or the scene's own name) -> its
        display name.
    """

    scenes: dict[str, str]
    conditions: dict[str, str]


#: Longest path shown in a message; a longer one keeps its start and its end.
MAX_PATH_SHOWN = 240


def _where(index: int, path: str) -> str:
    if len(path) > MAX_PATH_SHOWN:
        path = f"{path[:120]}...{path[-100:]}"
    return f"displays.scenes.{index} ({path})"


def _is_file(path: str) -> bool:
    try:
        return Path(path).is_file()
    except (OSError, ValueError):  # a name too long for the file system, a NUL byte
        return False


def _load(index: int, path: str) -> Scene:
    """The scene of entry ``index``, or :class:`ConfigError` with the CLI's message."""
    if not _is_file(path):
        where = (" (check the path)" if Path(path).is_absolute() else ": a relative path is "
                 f"read from the workflow's working directory {os.getcwd()} (give the path "
                 "from there, or an absolute one)")
        raise ConfigError(bounded(f"{_where(index, path)}: scene file not found{where}"))
    try:
        with warnings.catch_warnings():
            # the margin rule gives the exact verdict on the console; not a parse's business
            warnings.simplefilter("ignore", HapfidWarning)
            return load_scene(path)
    except HapfidError as exc:
        raise ConfigError(bounded(f"displays.scenes.{index}: {exc}")) from None
    except OSError as exc:  # e.g. no permission to read it
        raise ConfigError(bounded(f"{_where(index, path)}: cannot read the scene file "
                                  f"({exc.strerror or exc})")) from None


def _variant_names(index: int, path: str, scene: Scene) -> list[str]:
    """The scene's condition names; the same name for two variants with ids is refused."""
    names: list[str] = []
    for _, variant in scene.variants():
        if variant.name in names and variant.name != scene.name:
            raise ConfigError(bounded(
                f"{_where(index, path)}: two variants are named {variant.name!r} (their "
                f"captures would share data/captures/{variant.name}/): give them distinct ids"))
        if variant.name not in names:  # variants without an id keep the scene's own name
            names.append(variant.name)
    return names


def display_scenes(paths: Sequence[str]) -> DisplayScenes:
    """Every listed display scene through the scene door, with names that cannot collide.

    Parameters
    ----------
    paths : sequence of str
        The config's ``displays.scenes``: scene files, absolute or relative to the working
        directory.

    Returns
    -------
    DisplayScenes
        Display names and condition names, in config order.

    Raises
    ------
    ConfigError
        One line naming the entry (``displays.scenes.N``) and its file: the scene's own
        refusal as ``hapfid margin FILE`` gives it, a file listed twice, two files with the
        same ``name``, or a condition name given twice.
    """
    files = [os.path.expanduser(str(p)) for p in paths]
    scenes: dict[str, str] = {}
    conditions: dict[str, str] = {}
    # the entry that first gave a file, a display name, a condition name
    by_file: dict[str, int] = {}
    by_name: dict[str, int] = {}
    by_condition: dict[str, int] = {}
    for index, path in enumerate(files):
        scene = _load(index, path)
        real = os.path.realpath(path)
        if real in by_file:
            raise ConfigError(bounded(f"{_where(index, path)}: the same file as "
                                      f"{_where(by_file[real], files[by_file[real]])}: list it "
                                      "once"))
        if scene.name in by_name:
            first = by_name[scene.name]
            raise ConfigError(bounded(
                f"{_where(index, path)} and {_where(first, files[first])} are both named "
                f"{scene.name!r} (each would write {DISPLAYS_DIR}/{scene.name}/): give one of "
                "them another name"))
        by_file[real] = by_name[scene.name] = index
        scenes[scene.name] = path
        for name in _variant_names(index, path, scene):
            if name in by_condition:
                first = by_condition[name]
                raise ConfigError(bounded(
                    f"{_where(index, path)} and {_where(first, files[first])} both have a "
                    f"variant named {name!r} (their captures would share data/captures/"
                    f"{name}/): give one of them another name or variant id"))
            by_condition[name] = index
            conditions[name] = scene.name
    return DisplayScenes(scenes, conditions)


def display_door(paths: Sequence[str]) -> DisplayScenes:
    """:func:`display_scenes` for a Snakefile: print the refusal and exit 1, no traceback.

    Parameters
    ----------
    paths : sequence of str
        The config's ``displays.scenes``.

    Returns
    -------
    DisplayScenes
        As :func:`display_scenes`.
    """
    try:
        return display_scenes(paths)
    except ConfigError as exc:
        print(f"hapfid: invalid configuration: {exc}", file=sys.stderr)
        raise SystemExit(1) from None
