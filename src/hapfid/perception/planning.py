"""Planning and running a perception study: power by simulation, and trial schedules.

Power. A study is simulated with the synthetic-participant model of
:mod:`hapfid.perception.synthetic` (Weber-fraction noise, a participant's own bias, the
start-extreme bias, the tunable's grid and range), centred on a stated effect: a line
``value = intercept + slope t_d`` (t_d in ms) for the delay experiments, a rising sigmoid for
the cut-off experiment. Each simulated study is analysed as a lab's would be: the paper's
repeated-measures ANOVA over the levels, and the participant-aware regression
(:mod:`hapfid.perception.mixed`). Power is the fraction of studies that detect the effect at
level ``alpha``:

- ``anova``: ANOVA p < alpha (the paper's test of "the levels differ");
- ``regression``: the participant-aware (1 - alpha) interval excludes zero, of the slope
  (delay experiments) or of the rise ``B_highf - B_lowf`` (cut-off experiment; its interval
  from the same leave-one-participant-out jackknife as the sigmoid's parameters).

Schedules. One file per participant in the trial-file schema with ``adjusted_value`` empty,
to be filled in as the study runs; the workflow then validates and analyses the filled files.
Every level has the same number of trials, half from each start extreme; the order is a
seeded random permutation per participant and experiment; consecutive trials alternate
between the start extremes, and which extreme comes first alternates between participants.

Defaults (:data:`DEFAULT_LEVELS`, :data:`DEFAULT_MODELS`) are the design of the paper's
section 6.3: its levels, its tunable grids and ranges, the Weber fractions it cites (0.039 for
stiffness, 0.147 for damping), and participant biases of 5 % (stiffness) and 15 % (damping),
the values of the workflow's config.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from types import MappingProxyType

import numpy as np

from .experiments import EXPERIMENTS, experiment
from .statistics import StatisticsError, sigmoid
from .synthetic import ExperimentModel, PerceptualModel
from .trials import TUNABLE_RANGES

__all__ = [
    "DEFAULT_LEVELS",
    "DEFAULT_MODELS",
    "Effect",
    "PowerResult",
    "anova_p",
    "design_theory",
    "expected_level_means",
    "plan_study",
    "schedule_trials",
    "simulate_power",
    "write_schedules",
]

# Levels in the unit a trial file states them in (ms for delays, Hz for cut-offs).
DEFAULT_LEVELS: MappingProxyType = MappingProxyType({
    "delay_stiffness": (0.0, 3.0, 6.0, 9.0, 12.0, 15.0),
    "delay_damping": (0.0, 7.0, 14.0, 21.0, 28.0, 35.0),
    "cutoff_damping": (0.1, 1.0, 5.0, 10.0, 50.0, 150.0),
})
# (Weber fraction, participant bias sd, adjustment step); the range is the tunable's.
_PERCEPTION = {"N/m": (0.039, 0.05, 5.0), "Ns/m": (0.147, 0.15, 0.25)}
DEFAULT_MODELS: MappingProxyType = MappingProxyType({
    name: ExperimentModel(*_PERCEPTION[EXPERIMENTS[name].quantity_unit], *TUNABLE_RANGES[name],
                          EXPERIMENTS[name].quantity_unit)
    for name in EXPERIMENTS
})
_FILE_UNIT = {"delay": "ms", "cutoff": "Hz"}


@dataclass(frozen=True)
class Effect:
    """The effect a study should detect: the population-mean setting at each level.

    Attributes
    ----------
    experiment : str
        Experiment name.
    parameters : mapping
        ``slope`` (per ms) and ``intercept`` (at zero delay) for a delay experiment; ``low``,
        ``high``, ``mid`` (log10 Hz) and ``slope`` (per decade) for the cut-off experiment.

    """

    experiment: str
    parameters: Mapping[str, float]

    _DEFAULTS = MappingProxyType({
        "delay_stiffness": {"slope": -0.22, "intercept": 75.0},
        "delay_damping": {"slope": -0.025, "intercept": 1.5},
        "cutoff_damping": {"low": 0.1, "high": 1.6, "mid": 0.5, "slope": 2.4},
    })

    @classmethod
    def parse(cls, name: str, text: str | None = None) -> Effect:
        """Build from ``"key=value,key=value"``; unnamed keys keep their defaults.

        Defaults: the paper's base cases (75 N/m, 1.5 Ns/m) with slopes -0.22 N/m and
        -0.025 Ns/m per ms (its Table 2 stiffness slope; -K for damping at K = 25 N/m); for the
        cut-off, a rise from the device's 0.1 Ns/m to 1.6 Ns/m centred at 10**0.5 Hz.

        Parameters
        ----------
        name : str
            Experiment name.
        text : str, optional
            ``key=value`` pairs separated by commas (the keys of :attr:`parameters`).

        Returns
        -------
        Effect

        """
        experiment(name)
        params = dict(cls._DEFAULTS[name])
        for item in filter(None, (text or "").split(",")):
            key, sep, value = item.partition("=")
            key = key.strip()
            if not sep or key not in params:
                raise ValueError(
                    f"--effect {item!r}: use key=value with keys {', '.join(params)} for {name}"
                )
            try:
                params[key] = float(value)
            except ValueError:
                raise ValueError(f"--effect {item!r}: {value!r} is not a number") from None
            if not math.isfinite(params[key]):
                raise ValueError(f"--effect {item!r}: give a finite number")
        return cls(name, MappingProxyType(params))

    def value(self, x_file: np.ndarray) -> np.ndarray:
        """Population-mean characterized value at levels given in the file unit (ms or Hz).

        Parameters
        ----------
        x_file : ndarray
            Condition levels in the trial file's unit (ms or Hz).

        """
        p, x = self.parameters, np.asarray(x_file, float)
        if experiment(self.experiment).model == "linear":
            return p["intercept"] + p["slope"] * x
        return sigmoid(np.log10(x), p["low"], p["high"], p["mid"], p["slope"])


def design_theory(name: str, levels: Sequence[float], values: Sequence[float]):
    """A theory layer of one experiment: the levels and the values settings centre on.

    Parameters
    ----------
    name : str
        Experiment name.
    levels : sequence of float
        Levels in the trial-file unit (delay in ms, cut-off in Hz).
    values : sequence of float
        Characterized value at each level, in the experiment's unit.

    Returns
    -------
    DataFrame
        Columns ``panel``, ``condition``, ``x`` (SI), ``value``, as
        :func:`hapfid.perception.synthesize_trials` and
        :func:`hapfid.perception.assemble_trials` read them.

    """
    import pandas as pd

    exp = experiment(name)
    factor = exp.condition_units[_FILE_UNIT[exp.condition]]
    levels = np.asarray(levels, float)
    return pd.DataFrame({
        "panel": exp.panel,
        "condition": [f"{name}-L{k + 1}" for k in range(levels.size)],
        "x": levels * factor,
        "value": np.asarray(values, float),
    })


def expected_level_means(
    values: Sequence[float], spec: ExperimentModel, start_bias_steps: float, *, nodes: int = 64
) -> np.ndarray:
    """Exact population mean of a setting at each level under the synthetic model.

    Averages the quantized, clipped setting over both start extremes (the design is balanced),
    the Weber noise (normal cell probabilities on the tunable's grid) and the participant bias
    (Gauss-Hermite quadrature). This is the estimand that Table 2's fits converge to as
    participants grow, the truth against which coverage is measured.

    Parameters
    ----------
    values : sequence of float
        Characterized value at each level.
    spec : ExperimentModel
        The experiment's perceptual model.
    start_bias_steps : float
        Steps a setting stops short on its start side.
    nodes : int
        Gauss-Hermite nodes over the participant bias.

    Returns
    -------
    ndarray
        One mean per level.

    """
    from scipy import special

    v = np.asarray(values, float)[:, None, None]
    t, w = np.polynomial.hermite_e.hermegauss(nodes)
    w = w / w.sum()
    target = v * (1.0 + spec.participant_bias_sd_fraction * t)[None, :, None]
    grid = np.arange(spec.start_low, spec.start_high + spec.step / 2, spec.step)
    edges = 0.5 * (grid[1:] + grid[:-1])
    total = np.zeros(v.shape[0])
    for side in (-1.0, 1.0):
        mean = target + side * start_bias_steps * spec.step
        sd = np.abs(target) * spec.weber_fraction
        with np.errstate(divide="ignore", invalid="ignore"):
            z = (edges[None, None, :] - mean) / sd
        z = np.where(sd > 0, z, np.where(edges[None, None, :] > mean, np.inf, -np.inf))
        below = 0.5 * special.erfc(-z / math.sqrt(2))  # P(raw < edge)
        cells = np.diff(np.concatenate(
            [np.zeros(below.shape[:2] + (1,)), below, np.ones(below.shape[:2] + (1,))], axis=2
        ), axis=2)
        total += 0.5 * ((cells * grid[None, None, :]).sum(axis=2) * w[None, :]).sum(axis=1)
    return total


@dataclass(frozen=True)
class PowerResult:
    """Power of one design.

    Attributes
    ----------
    participants, trials_per_level, studies : int
        The design and the number of simulated studies.
    anova, regression : float
        Fraction of studies that detect the effect by each test (see the module docstring).
    failed : int
        Studies whose regression could not be fitted (counted as not detecting).

    """

    participants: int
    trials_per_level: int
    studies: int
    anova: float
    regression: float
    failed: int


def _model(
    name: str, participants: int, trials_per_level: int, seed: int, spec: ExperimentModel,
    start_bias_steps: float,
) -> PerceptualModel:
    model = PerceptualModel(participants, trials_per_level, seed, start_bias_steps,
                            MappingProxyType({name: spec}))
    model.check()
    return model


def simulate_power(
    effect: Effect,
    participants: int,
    trials_per_level: int,
    *,
    levels: Sequence[float] | None = None,
    spec: ExperimentModel | None = None,
    start_bias_steps: float = 0.5,
    studies: int = 200,
    alpha: float = 0.05,
    seed: int = 0,
) -> PowerResult:
    """Power of a design against ``effect``, by simulating ``studies`` studies.

    Parameters
    ----------
    effect : Effect
        The population-mean settings to detect.
    participants, trials_per_level : int
        The design (trials per level even: half from each start extreme).
    levels : sequence of float, optional
        Levels in the file unit (default :data:`DEFAULT_LEVELS`).
    spec : ExperimentModel, optional
        Perceptual model (default :data:`DEFAULT_MODELS`).
    start_bias_steps : float
        Steps a setting stops short on its start side.
    studies : int
        Simulated studies; study ``k`` uses seed ``(seed, k)``, the same for every design.
    alpha : float
        Level of the tests.
    seed : int
        Base seed.

    Returns
    -------
    PowerResult

    """
    from .synthetic import synthesize_trials

    name = effect.experiment
    levels = DEFAULT_LEVELS[name] if levels is None else tuple(levels)
    spec = DEFAULT_MODELS[name] if spec is None else spec
    theory = design_theory(name, levels, effect.value(levels))
    model = _model(name, participants, trials_per_level, 0, spec, start_bias_steps)
    x_file = np.asarray(levels, float)
    hits_anova = hits_regression = failed = 0
    for k in range(studies):
        study = replace(model, seed=int(np.random.SeedSequence([seed, k]).generate_state(1)[0]))
        cells = _cell_means(synthesize_trials(theory, study), x_file)
        hits_anova += bool(anova_p(cells) < alpha)
        try:
            detected = _regression_detects(cells, x_file, name, 1.0 - alpha)
        except StatisticsError:
            failed += 1
            detected = False
        hits_regression += detected
    return PowerResult(participants, trials_per_level, studies, hits_anova / studies,
                       hits_regression / studies, failed)


def _cell_means(trials, x_file: np.ndarray) -> np.ndarray:
    """Participants x levels table of mean settings (levels in the order of ``x_file``)."""
    who = np.unique(trials["participant"].to_numpy(str), return_inverse=True)[1]
    level = np.abs(trials["condition_value"].to_numpy(float)[:, None] - x_file[None, :]).argmin(1)
    sums = np.zeros((who.max() + 1, x_file.size))
    counts = np.zeros_like(sums)
    np.add.at(sums, (who, level), trials["adjusted_value"].to_numpy(float))
    np.add.at(counts, (who, level), 1.0)
    return sums / counts


def anova_p(cells: np.ndarray) -> float:
    """One-way repeated-measures ANOVA p of a participants x levels table of cell means.

    The sums-of-squares computation of statsmodels' ``AnovaRM`` on a balanced design (which
    :func:`hapfid.perception.rm_anova` calls), without its table handling: planning runs
    it thousands of times.

    Parameters
    ----------
    cells : ndarray
        Participants x levels.

    Returns
    -------
    float
        The uncorrected p value (1.0 when the settings do not vary at all).

    """
    from scipy import stats

    n, k = cells.shape
    grand = cells.mean()
    ss_levels = n * float(((cells.mean(axis=0) - grand) ** 2).sum())
    ss_subjects = k * float(((cells.mean(axis=1) - grand) ** 2).sum())
    ss_error = float(((cells - grand) ** 2).sum()) - ss_levels - ss_subjects
    if ss_error <= 0:
        return 0.0 if ss_levels > 0 else 1.0
    F = (ss_levels / (k - 1)) / (ss_error / ((k - 1) * (n - 1)))
    return float(stats.f.sf(F, k - 1, (k - 1) * (n - 1)))


def _regression_detects(cells: np.ndarray, x_file: np.ndarray, name: str, confidence: float):
    from .mixed import fit_linear_mixed

    n, k = cells.shape
    groups = np.repeat(np.arange(n), k)
    if experiment(name).model == "linear":
        slope = fit_linear_mixed(np.tile(x_file, n), cells.ravel(), groups,
                                 confidence=confidence, mixedlm=False).parameters[0]
        return bool(slope.ci_low > 0 or slope.ci_high < 0)
    return _rise_detected(np.tile(np.log10(x_file), n), cells.ravel(), groups, confidence)


def _rise_detected(x: np.ndarray, y: np.ndarray, g: np.ndarray, confidence: float) -> bool:
    """Jackknife interval of B_highf - B_lowf excludes zero."""
    from .mixed import _sigmoid_estimate, jackknife_interval

    n = int(g.max()) + 1
    fits = [_sigmoid_estimate(x, y), *(_sigmoid_estimate(x[g != k], y[g != k]) for k in range(n))]
    if any(f is None for f in fits):
        raise StatisticsError("sigmoid fit did not converge on a leave-one-out resample")
    rise = np.array([f[1] - f[0] for f in fits])
    low, high = jackknife_interval(rise[0], rise[1:], n, confidence)
    return bool(low > 0 or high < 0)


def plan_study(
    effect: Effect,
    participants: int,
    trials_per_level: int,
    *,
    target_power: float = 0.8,
    max_participants: int = 60,
    progress: Callable[[PowerResult], None] | None = None,
    **options,
) -> tuple[PowerResult, dict[str, int | None], list[PowerResult]]:
    """Power of the given design and the smallest number of participants reaching a target.

    The smallest N is found by bisection over ``[3, max_participants]`` for each test (power
    grows with N; the same seeded studies are used at every N, which keeps the simulated power
    curve nearly monotone).

    Parameters
    ----------
    effect : Effect
        The effect to detect.
    participants, trials_per_level : int
        The design to report.
    target_power : float
        Power to reach.
    max_participants : int
        Largest N searched; ``None`` is reported when even that falls short.
    progress : callable, optional
        Called with each :class:`PowerResult` as it is computed.
    **options
        Passed to :func:`simulate_power` (levels, spec, start_bias_steps, studies, alpha,
        seed).

    Returns
    -------
    tuple
        (power at ``participants``, {"anova": N or None, "regression": N or None}, every
        design simulated, sorted by N).

    """
    cache: dict[int, PowerResult] = {}

    def power(n: int) -> PowerResult:
        if n not in cache:
            cache[n] = simulate_power(effect, n, trials_per_level, **options)
            if progress:
                progress(cache[n])
        return cache[n]

    here = power(participants)
    smallest: dict[str, int | None] = {}
    for test in ("anova", "regression"):
        lo, hi = 3, max_participants
        if getattr(power(hi), test) < target_power:
            smallest[test] = None
            continue
        while lo < hi:  # smallest n in [lo, hi] with power >= target
            mid = (lo + hi) // 2
            if getattr(power(mid), test) >= target_power:
                hi = mid
            else:
                lo = mid + 1
        smallest[test] = lo
    return here, smallest, [cache[n] for n in sorted(cache)]


def schedule_trials(
    experiments: Sequence[str],
    participants: int,
    *,
    trials_per_level: int = 2,
    seed: int = 0,
    levels: Mapping[str, Sequence[float]] | None = None,
    prefix: str = "P",
):
    """Trial schedules: one table per participant, in the trial-file schema, values empty.

    Parameters
    ----------
    experiments : sequence of str
        Experiments, run in this order (one block each, trial_order restarting at 1).
    participants : int
        Number of participants (>= 1).
    trials_per_level : int
        Trials per level, even (half from each start extreme).
    seed : int
        Seed; participant ``p`` of experiment ``e`` draws from the stream ``(seed, e, p)``.
    levels : mapping, optional
        Experiment -> levels in the file unit (default :data:`DEFAULT_LEVELS`).
    prefix : str
        Participant identifiers are ``{prefix}01``, ``{prefix}02``, ...

    Returns
    -------
    dict
        Participant identifier -> DataFrame with the columns of the trial file
        (:data:`hapfid.perception.TRIAL_FIELDS`, then ``notes``), ``adjusted_value`` empty.

    """
    import pandas as pd

    from .trials import TRIAL_FIELDS

    if participants < 1:
        raise ValueError(f"participants must be >= 1, got {participants}")
    if trials_per_level < 2 or trials_per_level % 2:
        raise ValueError(f"trials per level must be even and >= 2, got {trials_per_level}")
    levels = dict(DEFAULT_LEVELS, **(levels or {}))
    width = max(2, len(str(participants)))
    out = {}
    for p in range(participants):
        who = f"{prefix}{p + 1:0{width}d}"
        blocks = []
        for name in experiments:
            exp = experiment(name)
            index = list(EXPERIMENTS).index(name)
            rng = np.random.default_rng([seed, index, p])
            lv = np.asarray(levels[name], float)
            half = trials_per_level // 2
            # Each level `half` times from each extreme; each extreme's trials in random order,
            # then interleaved so that consecutive trials alternate between the extremes.
            low, high = (rng.permutation(np.repeat(lv, half)) for _ in range(2))
            first, second = (low, high) if p % 2 == 0 else (high, low)
            names = ("low", "high") if p % 2 == 0 else ("high", "low")
            value = np.empty(2 * first.size)
            value[0::2], value[1::2] = first, second
            start = np.tile(names, first.size)
            blocks.append(pd.DataFrame({
                "participant": who,
                "experiment": name,
                "condition_value": value,
                "condition_unit": _FILE_UNIT[exp.condition],
                "start_extreme": start,
                "adjusted_value": np.nan,
                "trial_order": np.arange(1, value.size + 1),
                "notes": "",
            }))
        out[who] = pd.concat(blocks, ignore_index=True)[[*TRIAL_FIELDS, "notes"]]
    return out


def write_schedules(schedules: Mapping[str, object], directory: str | Path) -> list[Path]:
    """Write each participant's schedule as ``{directory}/{participant}.csv``.

    Refuses to overwrite an existing file (it may already hold a participant's settings).

    Parameters
    ----------
    schedules : mapping
        From :func:`schedule_trials`.
    directory : path
        Output directory (created).

    Returns
    -------
    list of Path
        The files written.

    """
    directory = Path(directory)
    paths = [directory / f"{who}.csv" for who in schedules]
    existing = [str(p) for p in paths if p.exists()]
    if existing:
        raise FileExistsError(
            f"{', '.join(existing)} already exist(s); a schedule may hold a participant's "
            "settings: choose another directory or remove the files first"
        )
    directory.mkdir(parents=True, exist_ok=True)
    for path, table in zip(paths, schedules.values(), strict=True):
        table.to_csv(path, index=False, float_format="%.10g", lineterminator="\n")
    return paths
