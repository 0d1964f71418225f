"""The project: the one folder whose ``data/`` and ``results/`` the CLI and the workflow share.

A hapfid project is a folder with ``config/config.yaml``: the workflow's working directory
(``snakemake`` runs there, or ``snakemake --directory ROOT``), where it reads
``data/captures/{scene}/`` and writes ``results/``. The CLI writes into the same places
whatever the current folder, so a capture made with ``hapfid capture`` from anywhere is one the
workflow sees. :func:`find_project` decides which folder that is, first match wins:

1. an explicit root (the CLI's ``--root DIR``);
2. the environment variable ``HAPFID_ROOT``;
3. the nearest folder at or above the current one with ``config/config.yaml``;
4. the source tree hapfid runs from, if it is a project (a ``git clone`` installed with
   ``pip install -e``: the repository itself);
5. else the current folder (as a plain ``data/`` and ``results/`` there).

The CLI says which one it took and how (:attr:`Project.how`), and prints every path it writes.
Needs only the standard library: the Snakefile may call it at parse time.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

__all__ = ["CONFIG_FILE", "ROOT_ENV", "Project", "find_project", "is_project"]

#: The file that makes a folder a project (relative to the folder).
CONFIG_FILE = Path("config", "config.yaml")
#: The environment variable naming the project root.
ROOT_ENV = "HAPFID_ROOT"


def is_project(path: str | Path) -> bool:
    """Whether ``path`` is a folder with ``config/config.yaml``.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    bool
    """
    return (Path(path) / CONFIG_FILE).is_file()


@dataclass(frozen=True)
class Project:
    """A project root and how it was found.

    Attributes
    ----------
    root : Path
        The folder (absolute).
    how : str
        How it was chosen, for the console: ``"--root"``, ``"$HAPFID_ROOT"``, ``"the current
        folder"`` or ``"found above the current folder"`` (it has ``config/config.yaml``),
        ``"the hapfid source tree"`` or ``"no project found: the current folder"``.
    """

    root: Path
    how: str

    @property
    def found(self) -> bool:
        """Whether the root is a project (has ``config/config.yaml``)."""
        return is_project(self.root)

    def captures(self, scene_name: str) -> Path:
        """``{root}/data/captures/{scene_name}``: where a scene's captures live.

        Parameters
        ----------
        scene_name : str
            The (variant) scene name.

        Returns
        -------
        Path
        """
        from .capture.layout import CAPTURE_DIR

        return self.root / CAPTURE_DIR / scene_name

    def displays(self, scene_name: str) -> Path:
        """``{root}/results/displays/{scene_name}``: a display's outputs.

        Parameters
        ----------
        scene_name : str
            The display's (scene's) name.

        Returns
        -------
        Path
        """
        from .display import DISPLAYS_DIR

        return self.root / DISPLAYS_DIR / scene_name

    def describe(self) -> str:
        """One line for the console: ``project: ROOT (how)``."""
        return f"project: {self.root} ({self.how})"


def _source_tree() -> Path:
    return Path(__file__).resolve().parents[2]


def find_project(
    root: str | Path | None = None,
    *,
    cwd: str | Path | None = None,
    environ: Mapping[str, str] | None = None,
) -> Project:
    """The project the CLI writes into (see the module docstring for the order).

    Parameters
    ----------
    root : str or Path, optional
        An explicit root (``--root``); it must be a project.
    cwd : str or Path, optional
        Where to start looking (default: the current folder).
    environ : mapping, optional
        The environment (default ``os.environ``).

    Returns
    -------
    Project

    Raises
    ------
    FileNotFoundError
        If ``root`` or ``$HAPFID_ROOT`` is given but has no ``config/config.yaml``.
    """
    environ = os.environ if environ is None else environ
    here = Path(cwd if cwd is not None else os.getcwd()).resolve()
    for given, how in ((root, "--root"), (environ.get(ROOT_ENV) or None, f"${ROOT_ENV}")):
        if given is None:
            continue
        path = (here / Path(given).expanduser()).resolve()
        if not is_project(path):
            raise FileNotFoundError(
                f"{how} = {given}: no {CONFIG_FILE} in {path}; a hapfid project is a folder "
                f"with {CONFIG_FILE} (the workflow's working directory, e.g. the repository)"
            )
        return Project(path, how)
    for folder in (here, *here.parents):
        if is_project(folder):
            return Project(folder, "found above the current folder" if folder != here
                           else "the current folder")
    tree = _source_tree()
    if is_project(tree) and (tree / "Snakefile").is_file():
        return Project(tree, "the hapfid source tree")
    return Project(here, "no project found: the current folder")
