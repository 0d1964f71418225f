"""Argument types of the ``hapfid`` command: a bad value is refused at parse time.

Every option's value is checked by its type here, before any work starts, and a refusal is one
line (``hapfid CMD: argument --x: VALUE ..., the limit, the fix``), exit status 2, never a
traceback (:class:`OneLineParser`). The types are shared by every command, so ``--duration``,
``--points``, ``-o`` and the study kit's numbers are refused alike (decision 0170).

Values that are scene fields (a band edge, a duration) take the scene door's own limits
(:data:`hapfid.validation.MAX_SCENE_MAGNITUDE`).
"""

from __future__ import annotations

import argparse
import math
import os
import re
from collections.abc import Callable
from pathlib import Path

__all__ = [
    "BandPair",
    "OneLineParser",
    "add_budget",
    "band",
    "band_edges",
    "budget",
    "file_name",
    "integer",
    "levels",
    "number",
    "output_dir",
    "output_file",
    "tolerance",
]

#: A name that becomes one file or folder name (a run, a participant prefix).
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")
#: Band edges in rad/s: the scene door's magnitude bound, both ways.
_BAND_LIMIT = 1e12


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose every refusal is one line on stderr, exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]  # noqa: D102
        from ..validation import bounded

        text = " ".join(message.split())
        self.exit(2, bounded(f"{self.prog}: {text} (see {self.prog} --help)") + "\n")


def _refuse(text: str, message: str) -> argparse.ArgumentTypeError:
    from ..validation import short_repr

    return argparse.ArgumentTypeError(f"{short_repr(text)} {message}")


def _float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise _refuse(text, "is not a number (give e.g. 0.5 or 1e-3)") from None
    if not math.isfinite(value):
        raise _refuse(text, "is not a finite number (give a finite value)")
    return value


def number(*, above: float | None = None, at_least: float | None = None,
           below: float | None = None, at_most: float | None = None,
           unit: str = "") -> Callable[[str], float]:
    """A type for a finite number within bounds (``above``/``below`` exclusive).

    Parameters
    ----------
    above, at_least, below, at_most : float, optional
        The bounds.
    unit : str, optional
        The unit, shown in the message (``"s"``).

    Returns
    -------
    callable
        ``str -> float`` raising :class:`argparse.ArgumentTypeError`.

    """
    checks = [(bound, ok, word) for bound, ok, word in (
        (above, float.__gt__, ">"), (at_least, float.__ge__, ">="),
        (below, float.__lt__, "<"), (at_most, float.__le__, "<=")) if bound is not None]
    wanted = " and ".join(f"{word} {bound:g}" for bound, _, word in checks)
    suffix = f" {unit}" if unit else ""

    def convert(text: str) -> float:
        value = _float(text)
        if not all(ok(value, float(bound)) for bound, ok, _ in checks):
            raise _refuse(text, f"is out of range: give a value {wanted}{suffix}")
        return value

    convert.__name__ = "number"
    return convert


def integer(*, at_least: int | None = None, at_most: int | None = None,
            even: bool = False) -> Callable[[str], int]:
    """A type for a whole number within bounds (inclusive).

    Parameters
    ----------
    at_least, at_most : int, optional
        The bounds.
    even : bool, optional
        Also require an even number.

    Returns
    -------
    callable
        ``str -> int`` raising :class:`argparse.ArgumentTypeError`.

    """

    def convert(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise _refuse(text, "is not a whole number (give e.g. 200)") from None
        if at_least is not None and value < at_least:
            raise _refuse(text, f"is too small: give a whole number >= {at_least}")
        if at_most is not None and value > at_most:
            raise _refuse(text, f"is too large: give a whole number <= {at_most}")
        if even and value % 2:
            raise _refuse(text, "is odd: give an even number (half from each start extreme)")
        return value

    convert.__name__ = "integer"
    return convert


def band(text: str) -> tuple[float, float]:
    """``W1:W2`` in rad/s: positive, increasing, within 1e-12 .. 1e12 (the scene door's bound).

    Parameters
    ----------
    text : str
        The band as given.

    Returns
    -------
    tuple of float

    """
    parts = text.split(":")
    if len(parts) != 2:
        raise _refuse(text, "is not a band: give W1:W2 in rad/s, e.g. 0.1:1000")
    return band_edges([_float(p) for p in parts], text)


def band_edges(edges: list[float], text: str) -> tuple[float, float]:
    """Two band edges in rad/s checked as :func:`band` checks them.

    Parameters
    ----------
    edges : list of float
        ``[W1, W2]``.
    text : str
        The band as given, for the message.

    Returns
    -------
    tuple of float

    """
    w1, w2 = edges
    if not (1 / _BAND_LIMIT <= w1 < w2 <= _BAND_LIMIT):
        raise _refuse(text, f"is not a band: give W1 < W2 in rad/s, both within "
                      f"{1 / _BAND_LIMIT:g} .. {_BAND_LIMIT:g}")
    return w1, w2


class BandPair(argparse.Action):
    """``--band W1 W2`` (``nargs=2`` of :func:`number`) checked as :func:`band_edges`."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: object, option_string: str | None = None) -> None:  # noqa: D102
        edges = list(values)  # type: ignore[call-overload]
        try:
            setattr(namespace, self.dest, band_edges(edges, " ".join(f"{v:g}" for v in edges)))
        except argparse.ArgumentTypeError as exc:
            parser.error(f"argument {option_string}: {exc}")


def tolerance(text: str) -> float:
    """A relative tolerance, ``10%`` or ``0.1``: more than 0, at most 100 %.

    Parameters
    ----------
    text : str
        The tolerance as given.

    Returns
    -------
    float

    """
    given = text.strip()
    value = _float(given[:-1]) / 100 if given.endswith("%") else _float(given)
    if not 0 < value <= 1:
        raise _refuse(text, "is out of range: give a tolerance > 0 and <= 100% (e.g. 10%)")
    return value


def levels(text: str) -> tuple[float, ...]:
    """Comma-separated levels: finite, at least two, all different.

    Parameters
    ----------
    text : str
        ``V,V,...``.

    Returns
    -------
    tuple of float

    """
    values = tuple(_float(v) for v in text.split(",") if v.strip())
    if len(values) < 2 or len(set(values)) != len(values):
        raise _refuse(text, "needs at least two different levels, each once (e.g. 0,5,10)")
    return values


def file_name(what: str) -> Callable[[str], str]:
    """A type for a name that becomes one file or folder name (no ``/``, no ``..``).

    Parameters
    ----------
    what : str
        What the name is (``"run name"``).

    Returns
    -------
    callable

    """

    def convert(text: str) -> str:
        if not _NAME.match(text) or ".." in text:
            raise _refuse(text, f"is not a {what}: letters, digits, '_', '.', '-', starting "
                          "with a letter or digit, at most 64 characters, no '/' or '..'")
        return text

    convert.__name__ = "name"
    return convert


def _writable_parent(path: Path, text: str) -> None:
    parent = path
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise _refuse(text, f"cannot be created: {parent} is a file, not a directory "
                      "(choose another path)")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise _refuse(text, f"cannot be written: no write permission on {parent} "
                      "(choose another path)")


def output_dir(text: str) -> str:
    """A directory to write into: not a file, not under a file, writable.

    Parameters
    ----------
    text : str
        The directory as given.

    Returns
    -------
    str

    """
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise _refuse(text, "is a file, not a directory (give a directory)")
    _writable_parent(path, text)
    return text


def output_file(text: str) -> str:
    """A file to write: not a directory, its folder not under a file, writable.

    Parameters
    ----------
    text : str
        The file as given.

    Returns
    -------
    str

    """
    path = Path(text)
    if path.is_dir():
        raise _refuse(text, "is a directory (give a file name, e.g. map.parquet)")
    _writable_parent(path.parent if str(path.parent) else Path("."), text)
    return text


def add_budget(parser: argparse.ArgumentParser) -> None:
    """The ``--memory-budget`` and ``--time-budget`` options of a command that estimates.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.

    """
    group = parser.add_argument_group("budgets (refuse up front what would exceed them)")
    group.add_argument("--memory-budget", default=None, metavar="SIZE",
                       help="peak memory allowed, e.g. 8GiB (default: $HAPFID_MEMORY_BUDGET, "
                            "else half the machine's memory)")
    group.add_argument("--time-budget", default=None, metavar="DURATION",
                       help="time allowed, e.g. 600, 30min, 2h (default: $HAPFID_TIME_BUDGET, "
                            "else 1 h)")


def budget(args: argparse.Namespace):  # noqa: ANN201 - a Budget (imported lazily)
    """The :class:`~hapfid.budget.Budget` of a command's parsed arguments.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed with :func:`add_budget`'s options.

    """
    from ..budget import Budget

    return Budget.resolve(args.memory_budget, args.time_budget)
