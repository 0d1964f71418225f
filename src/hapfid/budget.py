"""Budgets: the time and memory a command may spend, checked against an estimate up front.

A command estimates its work from its arguments before it starts (:class:`Estimate`: bytes
and seconds, from the sizes that drive the cost and rates measured on the 2-core reference
machine) and refuses, in one line, what exceeds its :class:`Budget`, naming the budget, how to
raise it and what to change instead. Nothing is refused for its parameter values alone: a
1 ns sample period, an hour-long capture or a 10^6-point atlas run when the budget serves
them (decision 0171).

The budgets:

* **memory**: ``--memory-budget`` or ``HAPFID_MEMORY_BUDGET`` (e.g. ``8GiB``, ``500MB``);
  default half of this machine's physical memory;
* **time**: ``--time-budget`` or ``HAPFID_TIME_BUDGET`` (seconds, or ``30min``, ``2h``);
  default one hour.

What exceeds the machine's whole memory no budget can serve, and the message says so.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass

from .exceptions import BudgetError

__all__ = [
    "DEFAULT_TIME_BUDGET_S",
    "Budget",
    "BudgetError",
    "Estimate",
    "atlas_estimate",
    "format_bytes",
    "grid_estimate",
    "loop_degree",
    "loop_roots_estimate",
    "parse_duration",
    "parse_size",
    "simulation_estimate",
    "study_plan_estimate",
]

#: Default time budget of one command, in s.
DEFAULT_TIME_BUDGET_S = 3600.0

# Rates measured on the 2-core reference machine (decision 0171 lists the measurements),
# rounded up: an estimate errs towards refusing late rather than early.
#: Eigenvalues of a dense n x n companion matrix: seconds per n^3, bytes per n^2.
ROOTS_S_PER_N3 = 3e-9
ROOTS_BYTES_PER_N2 = 24.0
#: Simulated capture: seconds and bytes per sample.
SIMULATION_S_PER_SAMPLE = 6e-6
SIMULATION_BYTES_PER_SAMPLE = 320.0
#: Atlas: seconds per point and grid frequency; bytes per point and grid frequency.
ATLAS_S_PER_POINT_FREQUENCY = 2e-6
ATLAS_BYTES_PER_POINT_FREQUENCY = 100.0
#: Study plan: seconds per simulated study, plus per participant of it.
PLAN_S_PER_STUDY = 0.2
PLAN_S_PER_PARTICIPANT = 2.5e-3
#: A theory or characterization frequency grid: seconds and bytes per frequency.
GRID_S_PER_POINT = 2e-5
GRID_BYTES_PER_POINT = 2000.0
#: What the interpreter and its imports hold before the work (bytes).
BASE_BYTES = 200e6

_UNITS = {"": 1, "b": 1, "kb": 1e3, "mb": 1e6, "gb": 1e9, "tb": 1e12, "kib": 2**10,
          "mib": 2**20, "gib": 2**30, "tib": 2**40}
_SECONDS = {"": 1, "s": 1, "min": 60, "h": 3600}


def parse_size(text: str) -> float:
    """Bytes of ``"8GiB"``, ``"500MB"``, ``"1e9"``.

    Parameters
    ----------
    text : str
        A positive size with an optional unit (B, kB, MB, GB, TB, KiB, MiB, GiB, TiB).

    Returns
    -------
    float

    """
    match = re.fullmatch(r"\s*([0-9.eE+-]+)\s*([A-Za-z]*)\s*", str(text))
    unit = match[2].lower() if match else ""
    try:
        value = float(match[1]) * _UNITS[unit] if match else math.nan
    except (KeyError, ValueError):
        value = math.nan
    if not (value > 0 and math.isfinite(value)):
        raise BudgetError(f"memory budget {text!r}: give a positive size such as 8GiB or 500MB")
    return value


def parse_duration(text: str) -> float:
    """Seconds of ``"600"``, ``"30min"``, ``"2h"``.

    Parameters
    ----------
    text : str
        A positive duration with an optional unit (s, min, h).

    Returns
    -------
    float

    """
    match = re.fullmatch(r"\s*([0-9.eE+-]+)\s*([a-z]*)\s*", str(text))
    try:
        value = float(match[1]) * _SECONDS[match[2]] if match else math.nan
    except (KeyError, ValueError):
        value = math.nan
    if not (value > 0 and math.isfinite(value)):
        raise BudgetError(f"time budget {text!r}: give a positive duration such as 600, "
                          "30min or 2h")
    return value


def _physical_bytes() -> float:
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # not POSIX: no machine bound known
        return math.inf


def format_bytes(n: float) -> str:
    """``n`` bytes in binary units (``7.3 TiB``).

    Parameters
    ----------
    n : float
        Bytes.

    """
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n / 2**10:.3g} KiB"


def _format_seconds(s: float) -> str:
    return f"{s:.3g} s" if s < 120 else f"{s / 60:.3g} min" if s < 7200 else f"{s / 3600:.3g} h"


@dataclass(frozen=True)
class Estimate:
    """The estimated cost of a piece of work.

    Attributes
    ----------
    what : str
        The work (``"the exact roots of the loop polynomial (degree 1000004)"``).
    memory_bytes, time_s : float
        Estimated peak memory and time.
    fix : str
        What to change instead of raising the budget.

    """

    what: str
    memory_bytes: float
    time_s: float
    fix: str


@dataclass(frozen=True)
class Budget:
    """A command's memory and time budget.

    Attributes
    ----------
    memory_bytes, time_s : float
        The budget.
    memory_source, time_source : str
        Where each came from (for the message).

    """

    memory_bytes: float
    time_s: float
    memory_source: str = "default: half the machine's memory"
    time_source: str = "default: 1 h"

    @classmethod
    def resolve(cls, memory: str | None = None, time: str | None = None) -> Budget:
        """The budget from options, else ``HAPFID_MEMORY_BUDGET``/``HAPFID_TIME_BUDGET``.

        Parameters
        ----------
        memory, time : str, optional
            ``--memory-budget`` and ``--time-budget`` as given.

        Returns
        -------
        Budget

        """
        env_memory = os.environ.get("HAPFID_MEMORY_BUDGET")
        env_time = os.environ.get("HAPFID_TIME_BUDGET")
        out = cls(_physical_bytes() / 2, DEFAULT_TIME_BUDGET_S)
        if memory or env_memory:
            source = "--memory-budget" if memory else "HAPFID_MEMORY_BUDGET"
            out = cls(parse_size(memory or env_memory), out.time_s, source, out.time_source)
        if time or env_time:
            source = "--time-budget" if time else "HAPFID_TIME_BUDGET"
            out = cls(out.memory_bytes, parse_duration(time or env_time), out.memory_source,
                      source)
        return out

    def check(self, estimate: Estimate, source: str) -> None:
        """Refuse ``estimate`` if it exceeds this budget.

        Parameters
        ----------
        estimate : Estimate
            The work's estimated cost.
        source : str
            The file or argument the work comes from, named first in the message.

        Raises
        ------
        BudgetError
            Naming the work, its estimate, the budget, how to raise it and the fix.

        """
        machine = _physical_bytes()
        if estimate.memory_bytes > self.memory_bytes:
            need = format_bytes(estimate.memory_bytes)
            if estimate.memory_bytes > machine:
                raise BudgetError(
                    f"{source}: {estimate.what} needs about {need} of memory, more than this "
                    f"machine's {format_bytes(machine)}: no budget can serve it; "
                    f"{estimate.fix}")
            raise BudgetError(
                f"{source}: {estimate.what} needs about {need} of memory, over the memory "
                f"budget of {format_bytes(self.memory_bytes)} ({self.memory_source}); raise "
                f"it with --memory-budget or HAPFID_MEMORY_BUDGET, or {estimate.fix}")
        if estimate.time_s > self.time_s:
            raise BudgetError(
                f"{source}: {estimate.what} takes about {_format_seconds(estimate.time_s)}, "
                f"over the time budget of {_format_seconds(self.time_s)} ({self.time_source}); "
                f"raise it with --time-budget or HAPFID_TIME_BUDGET, or {estimate.fix}")


# --- the estimates ---------------------------------------------------------------------------
def loop_degree(scene, delay_s: float | None = None,  # noqa: ANN001 - a Scene
                sample_period_s: float | None = None) -> int:
    """Degree of the sampled loop's characteristic polynomial: the delay plus a few.

    Parameters
    ----------
    scene : Scene
        The display.
    delay_s, sample_period_s : float, optional
        Replacing the scene's (an atlas's knobs).

    Returns
    -------
    int
        Delay samples plus the device (2), the velocity estimate (1), the filter (1) and one
        sample of the zero-order hold: an upper bound within a few of the exact degree.

    """
    T = scene.sample_period_s if sample_period_s is None else sample_period_s
    return int(round((scene.delay_s if delay_s is None else delay_s) / T)) + 5


def loop_roots_estimate(scene, times: float = 1.0) -> Estimate | None:  # noqa: ANN001
    """The exact stability verdict (the loop polynomial's roots) of a sampled scene.

    Parameters
    ----------
    scene : Scene
        The display; ``None`` is returned for a scene without the sampling effect.
    times : float, optional
        How many such computations the command makes (``hapfid margin``: the verdict and the
        margin searches).

    Returns
    -------
    Estimate or None

    """
    if not scene.has("sampling"):
        return None
    n = loop_degree(scene)
    return Estimate(
        f"the exact stability verdict (roots of a degree-{n} loop polynomial: the delay is "
        f"{n - 5} samples of T = {scene.sample_period_s:g} s)",
        BASE_BYTES + ROOTS_BYTES_PER_N2 * n * n, times * ROOTS_S_PER_N3 * n**3,
        "shorten effects.delay.delay_s (in samples of render.sample_period_s)")


def grid_estimate(n_points: int, variants: int = 1) -> Estimate:
    """The impedances (and figure or fit) of ``variants`` scenes on ``n_points`` frequencies.

    Parameters
    ----------
    n_points : int
        Frequencies of the grid (``--points``).
    variants : int, optional
        Scenes evaluated on it.

    Returns
    -------
    Estimate

    """
    n = n_points * variants
    return Estimate(f"{variants} scene(s) on a grid of {n_points} frequencies",
                    BASE_BYTES + GRID_BYTES_PER_POINT * n, GRID_S_PER_POINT * n,
                    "give fewer --points")


def simulation_estimate(scene, duration_s: float) -> Estimate:  # noqa: ANN001
    """A simulated capture of ``duration_s`` of ``scene``.

    Parameters
    ----------
    scene : Scene
        The display.
    duration_s : float
        The run's length.

    Returns
    -------
    Estimate

    """
    n = duration_s / scene.sample_period_s
    return Estimate(
        f"a simulated capture of {duration_s:g} s ({n:.3g} samples of T = "
        f"{scene.sample_period_s:g} s)",
        BASE_BYTES + SIMULATION_BYTES_PER_SAMPLE * n, SIMULATION_S_PER_SAMPLE * n,
        "record a shorter --duration (several runs pool into one estimate)")


def atlas_estimate(points: int, n_points: int, chunks: int = 1,
                   budget: Budget | None = None, degree: int = 0) -> Estimate:
    """An atlas of ``points`` grid points, each fitted on ``n_points`` frequencies.

    Parameters
    ----------
    points : int
        Points of the whole map (K x B x knob settings).
    n_points : int
        Frequencies of the characterization grid.
    chunks : int, optional
        The map is computed as one chunk of ``chunks`` (``--chunk I/N``).
    budget : Budget, optional
        The budget the advised chunk count fits (default :meth:`Budget.resolve`).
    degree : int, optional
        Degree of the loop polynomial whose roots give each point's verdict (0: unsampled);
        the roots of a chunk's points are found in one batch.

    Returns
    -------
    Estimate

    """
    per_chunk = math.ceil(points / chunks)
    per_point = ATLAS_BYTES_PER_POINT_FREQUENCY * n_points + ROOTS_BYTES_PER_N2 * degree**2
    need = BASE_BYTES + per_point * per_chunk
    room = max(1.0, (budget or Budget.resolve()).memory_bytes - BASE_BYTES)
    advice = math.ceil(per_point * points / room)
    if per_point > room:  # one point alone does not fit: chunks cannot help
        return Estimate(
            f"an atlas point's verdict (roots of a degree-{degree} loop polynomial)",
            BASE_BYTES + per_point, ROOTS_S_PER_N3 * degree**3,
            "give smaller --delay values (the loop's degree is the delay in samples)")
    return Estimate(
        f"an atlas of {per_chunk} points x {n_points} frequencies"
        + (f", each with a degree-{degree} loop verdict" if degree else "")
        + (f" (one chunk of {chunks})" if chunks > 1 else ""),
        need, per_chunk * (ATLAS_S_PER_POINT_FREQUENCY * n_points + ROOTS_S_PER_N3 * degree**3),
        f"compute it in chunks, one job each: --chunk I/{max(advice, 2 * chunks)} for "
        "I = 0, 1, ... (hapfid.atlas.join_atlas joins them), or fewer points")


def study_plan_estimate(participants: int, max_participants: int, studies: int) -> Estimate:
    """``hapfid study plan``: the requested N, the largest N and the bisections between.

    Parameters
    ----------
    participants, max_participants, studies : int
        As given to the plan.

    Returns
    -------
    Estimate

    """
    designs = 1 + 2 * math.ceil(math.log2(max(2, max_participants - 2)))

    def cost(n: int) -> float:
        return studies * (PLAN_S_PER_STUDY + PLAN_S_PER_PARTICIPANT * n)

    largest = max(participants, max_participants)
    return Estimate(
        f"a plan of {studies} simulated studies at N = {participants} and at up to "
        f"{designs} designs up to N = {max_participants}",
        BASE_BYTES + 2000.0 * largest, cost(participants) + designs * cost(max_participants),
        "fewer --participants, --max-participants or --studies")
