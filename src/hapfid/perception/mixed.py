"""Participant-aware statistics of Table 2: intervals that treat participants as the units.

Table 2 as the paper computed it (:func:`hapfid.perception.analyze`) fits its regressions to
one point per participant and level and gives intervals that treat those points as
independent. A participant's own bias, shared by all its points, then makes the intervals of
intercepts and plateaus too narrow (decision record 0100). This module gives the same
regressions with intervals that treat participants, not points, as the independent units:

- Delay experiments (linear): the linear mixed model with a random intercept and a random
  slope per participant. In the balanced design the workflow enforces (every participant at
  every level, the same number of trials), its fixed-effect estimates equal the paper's
  least-squares estimates and its exact small-sample intervals are the two-stage ones: the
  per-participant lines, then a Student-t interval on ``N - 1`` degrees of freedom over
  participants. statsmodels ``MixedLM`` (REML) fits the same model as the cross-check (its
  Wald intervals are kept beside); it is the result when a design is unbalanced
  (:func:`fit_linear_mixed`).
- Cut-off experiment (sigmoid): the paper's pooled least-squares estimate, with a
  leave-one-participant-out (cluster) jackknife standard error and t quantiles on ``N - 1``
  degrees of freedom for the plateaus and the midpoint, and for the slope the inverted
  participant score test (:func:`slope_score_interval`, t on ``N - 1``: each participant's
  efficient score is one observation, as each participant's line is in the delay
  regressions); or, on request, a participant-level cluster bootstrap (resample participants
  with replacement, refit, percentile interval). The jackknife is the default: it is
  deterministic, costs N refits, and covers better than the percentile bootstrap with few
  participants (``benchmarks/perception_calibration.py``, decision record 0101). Its Wald
  interval of the slope under-covered with 8 participants (decision record 0125); the score
  interval's end is 0 or ``inf`` (unbounded) where the score statistic does not cross the
  critical value stably.

The ``method`` of every fit states which of these produced its intervals.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from .experiments import EXPERIMENTS, experiment
from .statistics import Parameter, StatisticsError, fit_sigmoid

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "SIGMOID_METHODS",
    "ParticipantFit",
    "ParticipantStatistics",
    "analyze_participants",
    "fit_linear_mixed",
    "fit_sigmoid_clustered",
    "jackknife_interval",
    "slope_score_interval",
    "table2_participant_aware",
]

SIGMOID_METHODS = ("jackknife", "bootstrap")
_TABLE_COLUMNS = (
    "experiment", "parameter", "estimate", "CI low (paper, pooled)", "CI high (paper, pooled)",
    "CI low (participant-aware)", "CI high (participant-aware)",
    "participant-aware unbounded end", "participant-aware method", "participants",
)


@dataclass(frozen=True)
class ParticipantFit:
    """A regression with participant-aware intervals.

    Attributes
    ----------
    model : str
        ``"linear"`` or ``"sigmoid"``.
    parameters : tuple of Parameter
        In the order of the paper's fit (slope, intercept / low, high, mid, slope).
    method : str
        How the intervals were computed, as the table states it.
    n_participants : int
        Participants (the independent units).
    confidence : float
        Confidence level of the intervals.
    notes : tuple of str
        What happened on the way (a fallback, failed resamples), empty when nothing did.
    mixedlm_parameters : tuple of Parameter
        Linear fits: statsmodels MixedLM's Wald intervals (t on N - 1), for comparison;
        empty when MixedLM was not fitted.
    unbounded : tuple of (str, str)
        The interval ends the data do not bound, as (parameter, ``"low"`` or ``"high"``):
        the reported end is then the edge of the parameter's range (0 for the sigmoid's
        slope, ``inf``), not a number the test found (decision record 0125).

    """

    model: str
    parameters: tuple[Parameter, ...]
    method: str
    n_participants: int
    confidence: float
    notes: tuple[str, ...] = ()
    mixedlm_parameters: tuple[Parameter, ...] = ()
    unbounded: tuple[tuple[str, str], ...] = ()

    def bounded(self, name: str) -> tuple[bool, bool]:
        """Whether the data bound the interval of ``name`` from below and from above.

        Parameters
        ----------
        name : str
            A parameter of the fit.

        Returns
        -------
        tuple of bool
            (low end bounded, high end bounded).
        """
        self[name]
        return (name, "low") not in self.unbounded, (name, "high") not in self.unbounded

    def __getitem__(self, name: str) -> Parameter:
        """The parameter called ``name``."""
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(f"{self.model} fit has no parameter {name!r}")


@dataclass(frozen=True)
class ParticipantStatistics:
    """Participant-aware statistics of one experiment.

    Attributes
    ----------
    experiment : str
        Experiment name.
    fit : ParticipantFit
        The regression with participant-aware intervals.

    """

    experiment: str
    fit: ParticipantFit

    #: Unit of each column of :meth:`to_frame` (``""``: dimensionless; None: text and flags).
    FRAME_UNITS: ClassVar[dict[str, str | None]] = {
        "experiment": None, "model": None, "method": None, "parameter": None,
        "estimate": "the row's unit", "ci_low": "the row's unit", "ci_high": "the row's unit",
        "ci_low_bounded": None, "ci_high_bounded": None, "unit": None, "confidence": "",
        "participants": "", "notes": None,
    }

    def to_frame(self) -> pd.DataFrame:
        """The participant-aware fit as a table, one row per parameter.

        Returns
        -------
        pandas.DataFrame
            The experiment, the model and its interval ``method``, each parameter's
            ``estimate``, ``ci_low``, ``ci_high`` in its ``unit``, and whether the data bound
            each end (``ci_low_bounded``, ``ci_high_bounded``: False where the end is the edge
            of the parameter's range, 0 or ``inf``, because no value beyond is rejected
            stably); ``notes`` is JSON text. Units in ``frame.attrs["units"]``;
            :meth:`from_frame` gives the statistics back exactly (MixedLM's cross-check
            intervals are not part of it).

        """
        from .._frames import dumps, frame

        f = self.fit
        rows = []
        for p in f.parameters:
            low_bounded, high_bounded = f.bounded(p.name)
            rows.append({
                "experiment": self.experiment, "model": f.model, "method": f.method,
                "parameter": p.name, "estimate": p.estimate, "ci_low": p.ci_low,
                "ci_high": p.ci_high, "ci_low_bounded": low_bounded,
                "ci_high_bounded": high_bounded, "unit": p.unit, "confidence": f.confidence,
                "participants": f.n_participants, "notes": dumps(list(f.notes)),
            })
        return frame({k: [r[k] for r in rows] for k in self.FRAME_UNITS}, self.FRAME_UNITS)

    @classmethod
    def from_frame(cls, frame: pd.DataFrame) -> list[ParticipantStatistics]:
        """The statistics of a :meth:`to_frame` table (one per experiment, in table order).

        Parameters
        ----------
        frame : pandas.DataFrame
            Rows written by :meth:`to_frame` (of one or several experiments).

        Returns
        -------
        list of ParticipantStatistics

        """
        import json

        out = []
        for name, rows in frame.groupby("experiment", sort=False):
            r = rows.iloc[0]
            params = tuple(Parameter(str(p.parameter), float(p.estimate), float(p.ci_low),
                                     float(p.ci_high), str(p.unit))
                           for p in rows.itertuples(index=False))
            unbounded = tuple((str(p.parameter), end) for p in rows.itertuples(index=False)
                              for end, ok in (("low", p.ci_low_bounded),
                                              ("high", p.ci_high_bounded)) if not bool(ok))
            fit = ParticipantFit(str(r.model), params, str(r.method), int(r.participants),
                                 float(r.confidence), tuple(json.loads(r.notes)),
                                 unbounded=unbounded)
            out.append(cls(str(name), fit))
        return out


def fit_linear_mixed(
    x: np.ndarray,
    y: np.ndarray,
    groups: Sequence,
    *,
    names: Sequence[str] = ("slope", "intercept"),
    units: Sequence[str] = ("", ""),
    confidence: float = 0.95,
    mixedlm: bool = True,
) -> ParticipantFit:
    """Linear mixed model ``y = slope x + intercept + u_p + v_p x + e`` with t intervals.

    The model has a random intercept ``u_p`` and a random slope ``v_p`` per participant (with
    any covariance ``D``). Its fixed effects' covariance is ``(D + s^2 (X'X)^-1) / N`` when
    every participant has the same x (the balanced design the workflow enforces); we estimate
    it without restricting ``D`` to be positive semi-definite, which is the sample
    covariance of the per-participant least-squares lines over N, and give the intervals
    ``estimate +- t(1 - a/2, N - 1) se`` (exact under normality: the two-stage
    summary-statistics interval). statsmodels ``MixedLM`` (REML) fits the same model and
    gives the same estimates and, when its ``D`` is interior, the same standard errors; where
    REML puts ``D`` on the boundary of the positive semi-definite cone (a random slope of
    zero variance; random effects perfectly correlated, which a bias proportional to the
    value produces) its Wald standard errors are larger and its intervals over-cover
    (decision record 0100). Its intervals are kept in ``mixedlm_parameters``. Without the
    same x for every participant, the MixedLM Wald intervals (t on N - 1) are the result.

    Parameters
    ----------
    x, y : array_like
        Regressor and response, one point per participant and level.
    groups : sequence
        Participant of each point.
    names, units : sequence of str
        Names and units of (slope, intercept).
    confidence : float
        Confidence level of the intervals.
    mixedlm : bool
        Also fit statsmodels ``MixedLM`` (random intercept, and random slope when every
        participant has >= 3 distinct x). Needed when the design is unbalanced.

    Returns
    -------
    ParticipantFit

    Raises
    ------
    StatisticsError
        Fewer than 3 participants, a participant with fewer than 2 distinct x, non-finite
        data, or (unbalanced) MixedLM does not converge.

    """
    from scipy import stats

    x, y = np.asarray(x, float).ravel(), np.asarray(y, float).ravel()
    g = np.unique(np.asarray(groups).astype(str), return_inverse=True)[1]
    n_groups = int(g.max()) + 1 if g.size else 0
    if x.shape != y.shape or g.shape != x.shape:
        raise StatisticsError(f"x, y and groups differ in length ({x.size}, {y.size}, {g.size})")
    if n_groups < 3 or not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise StatisticsError(f"a mixed model needs >= 3 participants and finite data, "
                              f"got {n_groups} participants")
    xs = [np.sort(x[g == k]) for k in range(n_groups)]
    if min(np.unique(v).size for v in xs) < 2:
        raise StatisticsError("a per-participant slope needs >= 2 distinct x in every participant")
    balanced = all(v.shape == xs[0].shape and np.array_equal(v, xs[0]) for v in xs)
    dof = n_groups - 1
    q = stats.t.ppf(0.5 + confidence / 2, dof)
    notes: list[str] = []
    wald: tuple[Parameter, ...] = ()
    if mixedlm or not balanced:
        random_slope = min(np.unique(v).size for v in xs) >= 3
        est, se, slope_too, notes = _mixedlm(x, y, g, random_slope)
        effects = "random intercept + slope" if slope_too else "random intercept"
        wald = _parameters(names, units, est, se, q)
    if balanced:
        lines = np.array([np.polyfit(x[g == k], y[g == k], 1) for k in range(n_groups)])
        est = lines.mean(axis=0)  # (slope, intercept); equals pooled least squares here
        se = lines.std(axis=0, ddof=1) / np.sqrt(n_groups)
        method = (f"linear mixed model, random intercept + slope per participant; "
                  f"balanced-design t({dof}) interval (two-stage)")
        params = _parameters(names, units, est, se, q)
    else:
        method = f"MixedLM REML, {effects} per participant; Wald t({dof})"
        params = wald
    return ParticipantFit("linear", params, method, n_groups, confidence, tuple(notes), wald)


def _parameters(names, units, est, se, q) -> tuple[Parameter, ...]:
    return tuple(
        Parameter(n, float(e), float(e - q * s), float(e + q * s), u)
        for n, u, e, s in zip(names, units, est, se, strict=True)
    )


def _mixedlm(
    x: np.ndarray, y: np.ndarray, g: np.ndarray, random_slope: bool
) -> tuple[np.ndarray, np.ndarray, bool, list[str]]:
    """MixedLM REML: (slope, intercept) estimates, their standard errors, random slope used."""
    import statsmodels.api as sm
    from statsmodels.tools.sm_exceptions import ConvergenceWarning, SingularMatrixWarning

    # Centred regressor for a well-conditioned fit; the intercept at x = 0 is mapped back.
    centre = float(x.mean())
    exog = sm.add_constant(x - centre, has_constant="add")
    notes: list[str] = []
    for slope_too in ((True, False) if random_slope else (False,)):
        exog_re = exog if slope_too else np.ones((x.size, 1))
        with warnings.catch_warnings():
            # MixedLM warns on its way (an optimizer retried, an estimate on the boundary of
            # the parameter space): we judge the outcome by convergence and a finite, positive
            # covariance of the fixed effects instead. Powell first: the gradient methods
            # stall on that boundary (decision record 0100).
            for category in (ConvergenceWarning, SingularMatrixWarning, RuntimeWarning):
                warnings.simplefilter("ignore", category)
            try:
                fitted = sm.MixedLM(y, exog, groups=g, exog_re=exog_re).fit(
                    reml=True, method=["powell", "lbfgs"]
                )
            except (np.linalg.LinAlgError, ValueError):
                fitted = None
        cov = None if fitted is None else np.asarray(fitted.cov_params(), float)[:2, :2]
        if fitted is not None and fitted.converged and np.all(np.isfinite(cov)) and (
            np.all(np.diag(cov) > 0)
        ):
            to_zero = np.array([[0.0, 1.0], [1.0, -centre]])  # -> (slope, intercept at 0)
            est = to_zero @ np.asarray(fitted.fe_params, float)[:2]
            se = np.sqrt(np.diag(to_zero @ cov @ to_zero.T))
            return est, se, slope_too, notes
        why = "did not converge" if fitted is None or not fitted.converged else (
            "has a singular covariance"
        )
        notes.append(f"MixedLM random-slope fit {why}; random intercept only" if slope_too
                     else f"MixedLM random-intercept fit {why}")
    raise StatisticsError("linear mixed model did not converge: " + "; ".join(notes))


def fit_sigmoid_clustered(
    x: np.ndarray,
    y: np.ndarray,
    groups: Sequence,
    *,
    names: Sequence[str] = ("low", "high", "mid", "slope"),
    units: Sequence[str] = ("", "", "", ""),
    confidence: float = 0.95,
    method: str = "jackknife",
    n_boot: int = 999,
    seed: int = 0,
) -> ParticipantFit:
    """The pooled sigmoid fit with intervals that resample participants.

    Parameters
    ----------
    x, y : array_like
        Regressor and response, one point per participant and level.
    groups : sequence
        Participant of each point.
    names, units : sequence of str
        Names and units of (low, high, mid, slope).
    confidence : float
        Confidence level of the intervals.
    method : {"jackknife", "bootstrap"}
        ``jackknife``: leave one participant out, ``se^2 = (N-1)/N sum (theta_i -
        mean theta)^2``, interval ``estimate +- t(1 - a/2, N - 1) se`` for the plateaus and
        the midpoint; the slope's interval inverts the participant score test instead
        (:func:`slope_score_interval`; its upper end is ``inf`` when the data do not bound
        it). ``bootstrap``: resample
        N participants with replacement ``n_boot`` times, refit, percentile interval.
    n_boot : int
        Bootstrap replicates (``method="bootstrap"`` only).
    seed : int
        Seed of the bootstrap resampling (``method="bootstrap"`` only).

    Returns
    -------
    ParticipantFit
        Estimates of the pooled fit (:func:`hapfid.perception.fit_sigmoid`); intervals NaN
        when fewer than two resamples could be fitted.

    Raises
    ------
    StatisticsError
        Fewer than 3 participants, or the pooled fit fails.

    """
    if method not in SIGMOID_METHODS:
        raise ValueError(f"method must be one of {SIGMOID_METHODS}, got {method!r}")
    x, y = np.asarray(x, float).ravel(), np.asarray(y, float).ravel()
    g = np.unique(np.asarray(groups).astype(str), return_inverse=True)[1]
    n_groups = int(g.max()) + 1 if g.size else 0
    if g.shape != x.shape:
        raise StatisticsError(f"x and groups differ in length ({x.size} vs {g.size})")
    if n_groups < 3:
        raise StatisticsError(f"participant resampling needs >= 3 participants, got {n_groups}")
    full = _sigmoid_estimate(x, y)
    if full is None:
        raise StatisticsError("sigmoid fit did not converge on the pooled data")
    rows = [np.flatnonzero(g == k) for k in range(n_groups)]
    if method == "jackknife":
        picks = [np.concatenate([r for j, r in enumerate(rows) if j != k]) for k in range(n_groups)]
    else:
        rng = np.random.default_rng(seed)
        draws = rng.integers(0, n_groups, size=(n_boot, n_groups))
        picks = [np.concatenate([rows[j] for j in draw]) for draw in draws]
    thetas = [_sigmoid_estimate(x[i], y[i]) for i in picks]
    good = np.array([t for t in thetas if t is not None])
    failed = len(thetas) - len(good)
    notes = (f"{failed} of {len(thetas)} resamples did not fit",) if failed else ()
    level = 0.5 + confidence / 2
    unbounded: list[tuple[str, str]] = []
    if len(good) < 2:
        low = high = np.full(4, np.nan)
    elif method == "jackknife":
        low, high = jackknife_interval(full, good, n_groups, confidence)
        # The slope's jackknife Wald interval under-covers with few participants (0.91 at
        # N = 8 on log scale): the participant score test, inverted (decision record 0125).
        search = _slope_score_search(x, y, g, full, confidence=confidence)
        low[3], high[3] = search.interval
        for end, why in zip(("low", "high"), search.why, strict=True):
            if why and np.isfinite(search.interval[0]):
                unbounded.append((names[3], end))
                notes += (f"{names[3]}: {'lower' if end == 'low' else 'upper'} end unbounded "
                          f"({why})",)
    else:
        low, high = np.quantile(good, [1 - level, level], axis=0)
    params = tuple(
        Parameter(n, float(e), float(lo), float(hi), u)
        for n, u, e, lo, hi in zip(names, units, full, low, high, strict=True)
    )
    text = (f"pooled fit; leave-one-participant-out jackknife, t({n_groups - 1}); "
            f"slope: participant score test inverted, t({n_groups - 1})" if method == "jackknife"
            else f"pooled fit; participant cluster bootstrap ({n_boot} resamples), percentile")
    return ParticipantFit("sigmoid", params, text, n_groups, confidence, notes,
                          unbounded=tuple(unbounded))


def slope_score_interval(
    x: np.ndarray,
    y: np.ndarray,
    groups: Sequence,
    estimate: Sequence[float],
    *,
    confidence: float = 0.95,
    span: float = 30.0,
    grid: int = 81,
) -> tuple[float, float]:
    """Interval of the sigmoid's slope by inverting a participant score test, t on N - 1.

    For a candidate slope ``s0`` the other three parameters are refitted to the pooled points
    with the slope held at ``s0``; each participant's efficient score for the slope at that
    fit (its share of the slope's gradient, with the part the refitted parameters absorb
    projected out, ``u_p = g_p,s - I_sn I_nn^-1 g_p,n``) is one observation, and
    ``t(s0) = mean(u) / (sd(u) / sqrt(N))``. The interval is the connected set of ``s0``
    around the estimate where ``|t(s0)| <= t(1 - a/2, N - 1)``. For a straight line the
    efficient score of participant p is ``Sxx (b_p - b0)``, so the interval is exactly the
    two-stage one of the delay regressions (:func:`fit_linear_mixed`); for the sigmoid it
    follows the curve's non-linearity instead of a Wald approximation, which is what the
    jackknife's log-scale Wald interval misses with few participants (decision record 0125).

    The numerics are robust by construction (decision record 0125). The refit with the slope
    held is separable: for a midpoint the plateaus are a two-column least-squares fit in
    closed form, and the midpoint maximizes the variance that fit explains, searched on a
    grid half a curve width apart around every level and then solved from its
    stationarity condition by bisection. It starts from nothing of the estimate, never
    returns NaN, and flags a refit whose midpoint runs to the edge of the search (no
    interior optimum) or whose objective is flat there. The efficient score projects the
    slope's column off the nuisance columns by twice-iterated Gram-Schmidt on the accurately
    evaluated ``phi``, ``1 - phi`` and ``phi (1 - phi)`` (no LAPACK call, so no singular
    matrix or SVD failure on any CPU), with a bound on its rounding error propagated to t.
    The test at ``s0`` is *decided* where ``|t|`` is farther from the critical value than
    that bound and the refit is regular; elsewhere it is undecided and does not reject.

    An end is reported only where the statistic crosses the critical value stably: the first
    decided rejection walking out from the estimate, with a decided acceptance on the grid
    before it, the crossing refined by Brent's method and decided on both sides at a relative
    distance of ``1e-7``. Otherwise the end is unbounded: 0 (low) or ``inf`` (high). This is
    what happens when the curve steepens into a step between two levels: the score vanishes
    like ``exp(-slope)``, t tends to a limit inside the critical values, and beyond some
    slope it is rounding noise that may cross them anywhere (issue 30).

    Parameters
    ----------
    x, y : array_like
        Regressor and response, one point per participant and level.
    groups : sequence
        Participant of each point.
    estimate : sequence of float
        The pooled fit's (low, high, mid, slope), slope > 0.
    confidence : float
        Confidence level.
    span : float
        The search runs from ``slope / span`` to ``slope * span``; an end the test does not
        reach there is reported as 0 (low) or ``inf`` (high): the data do not bound it.
    grid : int
        Log-spaced candidate slopes of the search (the crossings are then refined).

    Returns
    -------
    tuple of float
        (low, high); ``low = 0`` or ``high = inf`` where the end is unbounded: no slope up to
        ``span`` times the estimate (down to ``1 / span`` of it) is rejected stably. (NaN, NaN)
        when the estimate is not a finite, positive slope or the data are not finite.

    """
    return _slope_score_search(x, y, groups, estimate, confidence=confidence, span=span,
                               grid=grid).interval


@dataclass(frozen=True)
class _SlopeSearch:
    """The score search of :func:`slope_score_interval`, with what it saw on its grid."""

    interval: tuple[float, float]
    slopes: np.ndarray  # the grid
    t: np.ndarray  # the score statistic on it (NaN where not computed)
    noise: np.ndarray  # bound on t's rounding error (inf where not computed)
    verdict: np.ndarray  # 1 decided rejected, -1 decided accepted, 0 undecided
    critical: float
    why: tuple[str, str]  # per end: "" (bounded) or why it is unbounded


#: Relative distance from a refined end at which the test must be decided on both sides.
_END_CHECK = 1e-7
#: Midpoint candidates of the refit: offsets from every level in curve widths 1/(ln10 slope).
_MID_OFFSETS = np.arange(-20.0, 20.25, 0.5)
_EPS = float(np.finfo(float).eps)
_REFIT_OK, _REFIT_EDGE, _REFIT_FLAT, _REFIT_DEGENERATE = 0, 1, 2, 3


def _slope_score_search(x, y, groups, estimate, *, confidence=0.95, span=30.0,
                        grid=81) -> _SlopeSearch:
    from scipy import optimize, stats

    x, y = np.asarray(x, float).ravel(), np.asarray(y, float).ravel()
    g = np.unique(np.asarray(groups).astype(str), return_inverse=True)[1]
    n_groups = int(g.max()) + 1 if g.size else 0
    q = float(stats.t.ppf(0.5 + confidence / 2, max(n_groups - 1, 1)))
    theta = np.asarray(estimate, float).ravel()
    nothing = np.zeros(0)
    if (theta.size != 4 or not np.all(np.isfinite(theta)) or not theta[3] > 0
            or n_groups < 2 or x.shape != y.shape or g.shape != x.shape
            or not (np.all(np.isfinite(x)) and np.all(np.isfinite(y)))):
        return _SlopeSearch((math.nan, math.nan), nothing, nothing, nothing, nothing, q,
                            ("no finite estimate or data", "no finite estimate or data"))
    member = np.eye(n_groups)[g]  # points x participants
    slopes = theta[3] * np.exp(np.linspace(-np.log(span), np.log(span), grid))
    centre = int(np.argmin(np.abs(slopes - theta[3])))

    def test(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        fitted, status = _refit_slope_fixed(x, y, s)
        t, noise = _score_t(x, y, member, fitted)
        verdict = np.zeros(s.size, int)
        regular = (status == _REFIT_OK) & np.isfinite(t) & np.isfinite(noise)
        verdict[regular & (np.abs(t) - noise > q)] = 1
        verdict[regular & (np.abs(t) + noise <= q)] = -1
        return t, noise, verdict

    t, noise, verdict = test(slopes)

    def excess(log_s: float) -> float:
        t0, _, v0 = test(np.array([math.exp(log_s)]))
        return float(abs(t0[0]) - q) if v0[0] != 0 else -q  # undecided: not rejected

    ends, why = [], []
    for steps, bound in ((range(centre - 1, -1, -1), 0.0), (range(centre + 1, grid), math.inf)):
        inner, end, reason = centre, bound, "no slope in the search is rejected stably"
        for k in steps:
            if verdict[k] <= 0:  # accepted, or undecided (cannot reject): the interval goes on
                inner = k
                continue
            # The first decided rejection: the end lies between the last slope not rejected
            # and this one, if the statistic crosses there stably.
            if inner != centre and verdict[inner] != -1:
                reason = "the score statistic is not decided before its first rejection"
                break
            try:
                root = math.exp(optimize.brentq(excess, math.log(slopes[inner]),
                                                math.log(slopes[k]), xtol=1e-13, rtol=1e-14))
            except ValueError:  # no sign change on the refined bracket
                reason = "the score statistic does not cross the critical value on the bracket"
                break
            out = -1.0 if bound == 0.0 else 1.0
            sides = np.array([root * (1 - out * _END_CHECK), root * (1 + out * _END_CHECK)])
            v = test(sides)[2]
            if v[0] == -1 and v[1] == 1:  # accepted inside, rejected outside: a stable end
                end, reason = root, ""
            else:
                reason = "the score statistic does not cross the critical value stably"
            break
        ends.append(end)
        why.append(reason)
    return _SlopeSearch((ends[0], ends[1]), slopes, t, noise, verdict, q, (why[0], why[1]))


_LN10 = math.log(10.0)


def _sigmoid_basis(x: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, ...]:
    """``phi``, ``1 - phi`` and ``phi (1 - phi)`` (B, n), each to full relative precision."""
    from scipy.special import expit

    z = _LN10 * theta[:, 3:4] * (x[None, :] - theta[:, 2:3])
    phi, comp = expit(z), expit(-z)
    return phi, comp, phi * comp


def _refit_slope_fixed(x: np.ndarray, y: np.ndarray,
                       slopes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least squares of (low, high, mid) with the slope held at each of ``slopes``.

    Separable: for a midpoint m the plateaus are the least-squares line of y on phi(x; m)
    (closed form), and m maximizes the explained sum of squares ``S_py^2 / S_pp``. The search
    evaluates it on candidates half a curve width apart (to 20 widths) around every level (and
    halfway between levels), then solves its stationarity condition by bisection between the
    best candidate's neighbours. Everything is on the levels (point counts as weights).

    Returns
    -------
    (theta, status)
        ``theta`` (B, 4) rows (low, high, mid, slope), always finite; ``status`` per row:
        ``_REFIT_OK``, ``_REFIT_EDGE`` (the best midpoint is the search's outermost: the fit
        runs away, no interior optimum), ``_REFIT_FLAT`` (no sign change of the derivative
        around the best candidate: the objective is flat to working precision there) or
        ``_REFIT_DEGENERATE`` (phi is constant over the levels, or y is).
    """
    s = np.asarray(slopes, float).ravel()
    levels, inverse, counts = np.unique(x, return_inverse=True, return_counts=True)
    n_l = counts.astype(float)
    ybar = np.bincount(inverse, weights=y) / n_l
    y_mean = float(n_l @ ybar / n_l.sum())
    yc = ybar - y_mean
    width = 1.0 / (_LN10 * s)
    between = (levels[:-1] + levels[1:]) / 2
    around = levels[None, :, None] + width[:, None, None] * _MID_OFFSETS[None, None, :]
    cands = np.concatenate([around.reshape(s.size, -1),
                            np.broadcast_to(between, (s.size, between.size))], axis=1)
    cands.sort(axis=1)

    def sums(m: np.ndarray, sl: np.ndarray) -> tuple[np.ndarray, ...]:
        # centred phi without cancellation: through phi or through 1 - phi, whichever is small
        th = np.zeros(m.shape + (4,))
        th[..., 2], th[..., 3] = m, sl
        phi, comp, w = _sigmoid_basis(levels, th.reshape(-1, 4))
        phi, comp, w = (a.reshape(m.shape + (levels.size,)) for a in (phi, comp, w))
        total = n_l.sum()
        p_mean, c_mean = phi @ n_l / total, comp @ n_l / total
        a = np.where((p_mean <= 0.5)[..., None], phi - p_mean[..., None],
                     -(comp - c_mean[..., None]))
        s_py, s_pp = (a * yc) @ n_l, (a * a) @ n_l
        s_wy, s_aw = (w * yc) @ n_l, (a * w) @ n_l
        return s_py, s_pp, s_wy, s_aw, p_mean, c_mean

    s_py, s_pp, *_ = sums(cands, np.broadcast_to(s[:, None], cands.shape))
    with np.errstate(all="ignore"):
        explained = np.where(s_pp > 0, s_py * s_py / s_pp, 0.0)
    best = np.argmax(explained, axis=1)
    rows = np.arange(s.size)
    lo = cands[rows, np.maximum(best - 1, 0)]
    hi = cands[rows, np.minimum(best + 1, cands.shape[1] - 1)]

    def slope_of_explained(m: np.ndarray) -> np.ndarray:
        # sign of d(S_py^2 / S_pp)/dm (a positive factor ln10 s / S_pp^2 dropped)
        s_py, s_pp, s_wy, s_aw, _, _ = sums(m, s)
        return s_py * (s_py * s_aw - s_pp * s_wy)

    d_lo, d_hi = slope_of_explained(lo), slope_of_explained(hi)
    bracketed = (d_lo > 0) & (d_hi < 0)
    m = _bracketed_root(slope_of_explained, lo, hi, d_lo, d_hi, bracketed, cands[rows, best])
    s_py, s_pp, _, _, p_mean, c_mean = sums(m, s)
    with np.errstate(all="ignore"):
        c = np.where(s_pp > 0, s_py / s_pp, 0.0)
    theta = np.stack([y_mean - c * p_mean, y_mean + c * c_mean, m, s], axis=1)
    status = np.full(s.size, _REFIT_OK)
    status[~bracketed] = _REFIT_FLAT
    status[(best == 0) | (best == cands.shape[1] - 1)] = _REFIT_EDGE
    degenerate = ~(s_pp > 0) | ~np.all(np.isfinite(theta), axis=1) | ~np.any(yc != 0)
    status[degenerate] = _REFIT_DEGENERATE
    theta[~np.all(np.isfinite(theta), axis=1), :2] = y_mean  # finite rows always
    return theta, status


def _bracketed_root(fn, a, b, fa, fb, bracketed, fallback, iterations=100):
    """Roots of ``fn`` (vectorized) in ``[a, b]`` with ``fa > 0 > fb``, by the Illinois method.

    Converges superlinearly and never leaves the bracket; a row stops when its bracket is a
    few ulps wide or ``fn`` is exactly 0. Rows not ``bracketed`` get ``fallback``.
    """
    a, b, fa, fb = (np.where(bracketed, v, 0.0) for v in (a, b, fa, fb))
    active = bracketed.copy()
    side = np.zeros(a.shape, int)
    for _ in range(iterations):
        with np.errstate(all="ignore"):
            c = b - fb * (b - a) / (fb - fa)
        c = np.where(np.isfinite(c) & (c > np.minimum(a, b)) & (c < np.maximum(a, b)), c,
                     0.5 * (a + b))
        fc = np.where(active, fn(np.where(active, c, a)), 0.0)
        flip = active & (fc * fb < 0)  # the root is between b and c: a <- b
        keep = active & ~flip
        a, fa = np.where(flip, b, a), np.where(flip, fb, fa)
        # Illinois: the end kept twice in a row has its value halved
        fa = np.where(keep & (side == -1), 0.5 * fa, fa)
        side = np.where(flip, 1, np.where(keep, -1, side))
        b, fb = np.where(active, c, b), np.where(active, fc, fb)
        active &= (fc != 0) & (np.abs(b - a) > 4 * _EPS * np.maximum(np.abs(a), np.abs(b)))
        if not active.any():
            break
    return np.where(bracketed, b, fallback)


def _project_off(column: np.ndarray, columns: Sequence[np.ndarray]) -> tuple[np.ndarray, ...]:
    """``column`` (B, n) projected off the span of ``columns`` (twice-iterated modified GS).

    Also returns kappa, the largest ratio of a column's norm to its norm after projection off
    the ones before it (inf for a dependent column, which is dropped).
    """
    kappa = np.ones(column.shape[0])
    basis: list[np.ndarray] = []
    for a in columns:
        size = np.linalg.norm(a, axis=1)
        e = a.copy()
        for _ in range(2):
            for b in basis:
                e -= (e * b).sum(axis=1, keepdims=True) * b
        rest = np.linalg.norm(e, axis=1)
        with np.errstate(all="ignore"):
            kappa = np.maximum(kappa, np.where(rest > 0, size / rest, np.inf))
            basis.append(np.where(rest[:, None] > 0, e / np.where(rest > 0, rest, 1.0)[:, None],
                                  0.0))
    v = column.copy()
    for _ in range(2):
        for b in basis:
            v -= (v * b).sum(axis=1, keepdims=True) * b
    return v, kappa


def _score_t(x: np.ndarray, y: np.ndarray, member: np.ndarray,
             theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Participant t statistic of the slope's efficient score at each row of ``theta``.

    The slope's column ``(high - low) ln10 (x - mid) phi (1 - phi)`` is projected off the
    nuisance columns (``1 - phi``, ``phi``, ``phi (1 - phi)``: they span those of low, high
    and mid) by twice-iterated modified Gram-Schmidt; a participant's efficient score is the
    projected column times its residuals, summed over its points.

    Returns
    -------
    (t, noise)
        t per row and a bound on its rounding error: ``C eps |column| (1 + kappa)`` on the
        projected column (kappa: the nuisance columns' conditioning, from their norms before
        and after projection), propagated to the mean and standard deviation of the scores.
        NaN and ``inf`` for a row that is not finite, has ``high == low`` or zero slope (the
        slope does not enter the curve), or whose scores are all equal.
    """
    theta = np.atleast_2d(np.asarray(theta, float))
    t, noise = np.full(theta.shape[0], np.nan), np.full(theta.shape[0], np.inf)
    n = member.shape[1]
    ok = np.all(np.isfinite(theta), axis=1) & (theta[:, 3] != 0) & (theta[:, 1] != theta[:, 0])
    if not ok.any() or n < 2:
        return t, noise
    th = theta[ok]
    phi, comp, w = _sigmoid_basis(x, th)
    r = y[None, :] - (th[:, :1] * comp + th[:, 1:2] * phi)
    column = w * (x[None, :] - th[:, 2:3])
    # Two bases of the same nuisance span: (1 - phi, phi, phi (1 - phi)), accurate where the
    # curve saturates (a step), and (1, h, h^2) with h = phi - 1/2 = tanh(z/2) / 2 centred and
    # scaled, well conditioned where it is nearly straight (a shallow slope). Each row keeps
    # the projection whose rounding bound is smaller.
    h = 0.5 * np.tanh(0.5 * _LN10 * th[:, 3:4] * (x[None, :] - th[:, 2:3]))
    h = (h - h.mean(axis=1, keepdims=True))
    with np.errstate(all="ignore"):
        h = h / np.where(np.abs(h).max(axis=1, keepdims=True) > 0,
                         np.abs(h).max(axis=1, keepdims=True), 1.0)
    v, kappa = _project_off(column, (comp, phi, w))
    v_poly, kappa_poly = _project_off(column, (np.ones_like(h), h, h * h))
    better = kappa_poly < kappa
    v[better], kappa[better] = v_poly[better], kappa_poly[better]
    scores = (v * r) @ member  # (B, N)
    # rounding of the projected column, and of the residuals (the plateaus may be far larger
    # than y where a refit runs away: low comp + high phi then cancels)
    size_r = 4.0 * _EPS * (np.abs(y)[None, :] + np.abs(th[:, :1] * comp) + np.abs(th[:, 1:2] * phi))
    error = (4.0 * x.size * _EPS * np.linalg.norm(column, axis=1) * kappa)[:, None] * (
        (np.abs(r) + size_r) @ member) + (np.abs(v) * size_r) @ member
    with np.errstate(all="ignore"):
        sd = scores.std(axis=1, ddof=1)
        value = np.sign(th[:, 1] - th[:, 0]) * scores.mean(axis=1) / (sd / math.sqrt(n))
        bound = (math.sqrt(n) + np.abs(value) * math.sqrt(n / (n - 1))) * error.max(axis=1) / sd
    good = np.isfinite(value) & (sd > 0)
    t[np.flatnonzero(ok)[good]] = value[good]
    noise[np.flatnonzero(ok)[good]] = np.where(np.isfinite(bound[good]), bound[good], np.inf)
    return t, noise


def jackknife_interval(
    estimate: np.ndarray, leave_one_out: np.ndarray, n_groups: int, confidence: float
) -> tuple[np.ndarray, np.ndarray]:
    """Jackknife interval ``estimate +- t(1 - a/2, N - 1) se`` over left-out participants.

    Parameters
    ----------
    estimate : array_like
        The statistic on all participants.
    leave_one_out : array_like
        The statistic with each participant left out in turn (one row each).
    n_groups : int
        Participants N (the t quantile's degrees of freedom are N - 1).
    confidence : float
        Confidence level.

    Returns
    -------
    tuple of ndarray
        (low, high), ``se^2 = (m - 1)/m sum (theta_i - mean theta)^2`` over the m rows.

    """
    from scipy import stats

    theta = np.asarray(leave_one_out, float)
    m = theta.shape[0]
    se = np.sqrt((m - 1) / m * ((theta - theta.mean(axis=0)) ** 2).sum(axis=0))
    q = stats.t.ppf(0.5 + confidence / 2, n_groups - 1)
    estimate = np.asarray(estimate, float)
    return estimate - q * se, estimate + q * se


def _sigmoid_estimate(x: np.ndarray, y: np.ndarray) -> np.ndarray | None:
    """Pooled sigmoid estimates, or None when the fit fails on these points."""
    with warnings.catch_warnings():
        # The covariance of a resample's fit is not used here; only its estimates are.
        warnings.simplefilter("ignore")
        try:
            fit = fit_sigmoid(x, y)
        except StatisticsError:
            return None
    return np.array([p.estimate for p in fit.parameters])


def analyze_participants(
    trials,
    *,
    sigmoid_x: str = "log10_hz",
    confidence: float = 0.95,
    sigmoid_method: str = "jackknife",
    n_boot: int = 999,
    seed: int = 0,
    mixedlm: bool = True,
) -> dict[str, ParticipantStatistics]:
    """Participant-aware statistics of every experiment in ``trials``.

    The same regressions as :func:`hapfid.perception.analyze` (delay in ms, the sigmoid on
    ``sigmoid_x``), on the same points (one mean per participant and level).

    Parameters
    ----------
    trials : DataFrame
        Canonical trials (:func:`hapfid.perception.assemble_trials`).
    sigmoid_x : {"log10_hz", "hz"}
        Regressor of the cut-off sigmoid.
    confidence : float
        Confidence level of the intervals.
    sigmoid_method : {"jackknife", "bootstrap"}
        Participant resampling of the sigmoid (:func:`fit_sigmoid_clustered`).
    n_boot : int
        Bootstrap replicates (``sigmoid_method="bootstrap"`` only).
    seed : int
        Seed of the bootstrap (``sigmoid_method="bootstrap"`` only).
    mixedlm : bool
        Also fit statsmodels MixedLM to the delay experiments (:func:`fit_linear_mixed`).

    Returns
    -------
    dict
        Experiment name -> :class:`ParticipantStatistics`, in the paper's order.

    """
    from .analysis import SIGMOID_X, participant_means

    if sigmoid_x not in SIGMOID_X:
        raise ValueError(f"sigmoid_x must be one of {sorted(SIGMOID_X)}, got {sigmoid_x!r}")
    out = {}
    present = set(trials["experiment"])
    for name in EXPERIMENTS:
        if name not in present:
            continue
        exp = experiment(name)
        means = participant_means(trials[trials["experiment"] == name])
        q, unit = exp.symbol, exp.quantity_unit
        if exp.model == "linear":
            slope = "alpha" if q == "K" else "beta"
            fit = fit_linear_mixed(
                means["x"].to_numpy(float) * 1e3, means["value"].to_numpy(float),
                means["participant"], names=(slope, f"{q}_0"),
                units=(f"{unit} per ms", unit), confidence=confidence, mixedlm=mixedlm,
            )
        else:
            transform, x_unit, slope_unit = SIGMOID_X[sigmoid_x]
            fit = fit_sigmoid_clustered(
                transform(means["x"].to_numpy(float)), means["value"].to_numpy(float),
                means["participant"], names=("B_lowf", "B_highf", "f_bar", "B_slope"),
                units=(unit, unit, x_unit, slope_unit), confidence=confidence,
                method=sigmoid_method, n_boot=n_boot, seed=seed,
            )
        out[name] = ParticipantStatistics(name, fit)
    return out


def table2_participant_aware(pooled: Mapping, aware: Mapping[str, ParticipantStatistics]):
    """Table 2's regression parameters with both intervals, one row per parameter.

    Parameters
    ----------
    pooled : mapping
        From :func:`hapfid.perception.analyze` (the paper's computation).
    aware : mapping
        From :func:`analyze_participants`, for the same trials.

    Returns
    -------
    DataFrame
        Columns: experiment, parameter (with unit), estimate (the paper's), the paper's pooled
        interval, the participant-aware interval, which of its ends are unbounded (``"low"``,
        ``"high"``, ``"low and high"`` or empty: the reported end is then 0 or ``inf``, the
        edge of the range, because no value beyond is rejected stably), the participant-aware
        method, participants.

    """
    import pandas as pd

    rows = []
    for name, st in pooled.items():
        fit = aware[name].fit
        for p in st.fit.parameters:
            a = fit[p.name]
            open_ends = [end for end, ok in zip(("low", "high"), fit.bounded(p.name),
                                                strict=True) if not ok]
            rows.append({
                "experiment": EXPERIMENTS[name].title,
                "parameter": f"{p.name} ({p.unit})",
                "estimate": p.estimate,
                "CI low (paper, pooled)": p.ci_low,
                "CI high (paper, pooled)": p.ci_high,
                "CI low (participant-aware)": a.ci_low,
                "CI high (participant-aware)": a.ci_high,
                "participant-aware unbounded end": " and ".join(open_ends),
                "participant-aware method": fit.method,
                "participants": fit.n_participants,
            })
    return pd.DataFrame(rows, columns=list(_TABLE_COLUMNS))
