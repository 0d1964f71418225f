"""The ``--root`` option of the commands that write into a project, and the project they use.

See :mod:`hapfid.project`: the CLI and the workflow share one project folder; a command says
which one it found (and how) when it writes to its default place there.
"""

from __future__ import annotations

import argparse
import sys

__all__ = ["add_root", "project"]

_HELP = ("project folder whose data/ and results/ this writes into (default: $HAPFID_ROOT, else "
         "the nearest folder up with config/config.yaml, else the hapfid source tree)")


def add_root(parser: argparse.ArgumentParser) -> None:
    """Add ``--root DIR`` to a subcommand's parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    """
    parser.add_argument("--root", default=None, metavar="DIR", help=_HELP)


def project(args: argparse.Namespace, command: str):  # noqa: ANN201 - a Project or None
    """The project of ``args.root``, announced on stderr; ``None`` after printing why not.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments (``root``).
    command : str
        The subcommand, for messages.

    Returns
    -------
    hapfid.project.Project or None
    """
    from ..project import find_project

    try:
        found = find_project(args.root)
    except FileNotFoundError as exc:
        print(f"hapfid {command}: {exc}", file=sys.stderr)
        return None
    print(found.describe(), file=sys.stderr)
    return found
