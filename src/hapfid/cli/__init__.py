"""The ``hapfid`` command: every subcommand module of this package, found at start-up."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence

from ._registry import SUBCOMMANDS, Configure, Runner, subcommand
from ._types import OneLineParser

__all__ = ["SUBCOMMANDS", "Configure", "Runner", "build_parser", "main", "subcommand"]

_DESCRIPTION = """\
How accurately does a haptic display render what it was asked to? hapfid computes a display's
rendered impedance (theory), records or simulates captures, estimates the impedance from them,
characterizes it as a mass-damper-spring, and traces every result back to its inputs.
Run `hapfid COMMAND --help` for a command's options; the workflow (`snakemake`) reproduces the
paper and runs your displays."""

_EPILOG = """\
your own display, from a scene file (docs/your-own-display.md):
  hapfid theory my_display.yaml              rendered and effective impedances (figure)
  hapfid characterize my_display.yaml        optimal mass-damper-spring model and its ADE
  hapfid margin my_display.yaml              exact stability, passivity and margins
  hapfid capture --scene my_display.yaml --port /dev/ttyACM0 --duration 120
  hapfid estimate data/captures/my_display/*.parquet --scene my_display.yaml

reproduce the paper: snakemake --cores 2 (README.md); check an output: hapfid audit FILE"""

#: Commands in the order a user meets them; any other command follows, by name.
_ORDER = ("theory", "characterize", "margin", "capture", "import", "estimate", "study",
          "audit", "diff", "release")


def _rank(name: str) -> tuple[int, str]:
    return (_ORDER.index(name) if name in _ORDER else len(_ORDER), name)


def _formatter(prog: str) -> argparse.HelpFormatter:
    # A fixed width: the help reads the same in any terminal (and in the docs).
    return argparse.RawDescriptionHelpFormatter(prog, width=100)


def _load_commands() -> None:
    for info in pkgutil.iter_modules(__path__):
        if not info.name.startswith("_"):
            importlib.import_module(f"{__name__}.{info.name}")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered subcommand.

    Returns
    -------
    argparse.ArgumentParser
    """
    from .. import __version__

    _load_commands()
    parser = OneLineParser(
        prog="hapfid", description=_DESCRIPTION, epilog=_EPILOG, formatter_class=_formatter,
    )
    parser.add_argument("--version", action="version", version=f"hapfid {__version__}")
    subs = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in sorted(SUBCOMMANDS, key=_rank):
        text, configure = SUBCOMMANDS[name]
        sub = subs.add_parser(name, help=text, description=text)
        sub.set_defaults(_runner=configure(sub))
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``hapfid`` console script.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status.
    """
    args = build_parser().parse_args(argv)
    return _run(args)


def _run(args: argparse.Namespace) -> int:
    """Run a command; a refusal that reaches here is still one line, never a traceback.

    The commands check their arguments at the door (:mod:`hapfid.cli._types`) and their
    budgets before the work; this is the net under them: any hapfid error (exit 2), a file
    that cannot be written (exit 1) or memory that ran out after all (exit 1).
    """
    from ..exceptions import HapfidError
    from ..validation import bounded

    command = " ".join(filter(None, ("hapfid", args.command, getattr(args, "action", None))))
    try:
        return int(args._runner(args) or 0)
    except HapfidError as exc:
        print(bounded(f"{command}: {' '.join(str(exc).split())}"), file=sys.stderr)
        return 2
    except OSError as exc:
        where = exc.filename or "a file"
        print(bounded(f"{command}: cannot use {where}: {exc.strerror or exc} (check the path "
                      "and its permissions)"), file=sys.stderr)
        return 1
    except MemoryError:
        print(f"{command}: ran out of memory; lower --memory-budget to be refused up front, "
              "or make the work smaller", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
