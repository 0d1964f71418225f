"""Statistics of Table 2: repeated-measures ANOVA, linear regression, four-parameter sigmoid.

The functions take plain arrays or a long table and know nothing of the experiments; see
:mod:`hapfid.perception.analysis` for how Table 2 applies them.

Sigmoid form. The paper prints B = B_lowf + (B_lowf - B_highf) / (1 + 10^((f_bar - f0) B_slope)),
which tends to B_lowf at low cut-off but to 2 B_lowf - B_highf (below zero for its own fitted
values) at high cut-off: it falls where its data rise. We fit the rising logistic

    y = low + (high - low) / (1 + 10^((mid - x) * slope)),

which tends to ``low`` as x -> -inf and to ``high`` as x -> +inf, with ``slope > 0`` (the same
curve with ``low``/``high`` swapped and ``-slope`` is refitted into this convention, so the
parameters are unique).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..exceptions import StatisticsError

__all__ = [
    "AnovaResult",
    "Fit",
    "Parameter",
    "StatisticsError",
    "fit_linear",
    "fit_sigmoid",
    "greenhouse_geisser",
    "huynh_feldt",
    "rm_anova",
    "sigmoid",
]


@dataclass(frozen=True)
class AnovaResult:
    """One-way repeated-measures ANOVA.

    Attributes
    ----------
    F, p : float
        F statistic and its p value.
    df_num, df_den : float
        Numerator (levels - 1) and denominator ((levels - 1)(subjects - 1)) degrees of freedom.
    n_subjects, n_levels : int
        Subjects and levels in the (balanced) design.
    epsilon_gg, p_gg : float
        Greenhouse-Geisser sphericity estimate (1 / (levels - 1) <= epsilon <= 1) and the p
        value with both degrees of freedom scaled by it. AnovaRM has no sphericity
        correction; Table 2 prints ``p`` like the paper, ``p_gg`` is the check on it.

    """

    F: float
    p: float
    df_num: float
    df_den: float
    n_subjects: int
    n_levels: int
    epsilon_gg: float
    p_gg: float


@dataclass(frozen=True)
class Parameter:
    """A fitted parameter with its confidence interval.

    Attributes
    ----------
    name : str
        Parameter name (as in Table 2).
    estimate : float
        Point estimate.
    ci_low : float
        Lower end of the confidence interval.
    ci_high : float
        Upper end of the confidence interval.
    unit : str
        Unit of the estimate (``"N/m per ms"``, ...); empty if dimensionless.

    """

    name: str
    estimate: float
    ci_low: float
    ci_high: float
    unit: str = ""


@dataclass(frozen=True)
class Fit:
    """A regression: its parameters (in model order), r^2 and the number of points.

    Attributes
    ----------
    model : str
        The fitted model (``"linear"`` or ``"sigmoid"``).
    parameters : tuple of Parameter
        The fitted parameters, in model order.
    r2 : float
        Coefficient of determination (NaN when y is constant).
    n : int
        Number of points fitted.
    confidence : float
        Level of the intervals (0.95).

    """

    model: str
    parameters: tuple[Parameter, ...]
    r2: float
    n: int
    confidence: float

    def __getitem__(self, name: str) -> Parameter:
        """The parameter called ``name``."""
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(f"{self.model} fit has no parameter {name!r}")


def rm_anova(
    data: pd.DataFrame, *, value: str, subject: str, within: str
) -> AnovaResult:
    """Repeated-measures ANOVA of ``value`` over the levels of ``within``.

    Repeated trials in a subject x level cell are averaged first (statsmodels' ``AnovaRM``
    with ``aggregate_func="mean"``). AnovaRM applies no sphericity correction; the result
    adds the Greenhouse-Geisser one (:func:`greenhouse_geisser`).

    Parameters
    ----------
    data : DataFrame
        Long table with the ``value``, ``subject`` and ``within`` columns.
    value, subject, within : str
        Column names.

    Returns
    -------
    AnovaResult

    Raises
    ------
    StatisticsError
        Fewer than two subjects or levels, or a subject missing a level (AnovaRM needs a
        complete design).

    """
    n_subjects, n_levels = data[subject].nunique(), data[within].nunique()
    if n_subjects < 2 or n_levels < 2:
        raise StatisticsError(
            "repeated-measures ANOVA needs >= 2 subjects and >= 2 levels, "
            f"got {n_subjects} and {n_levels}"
        )
    if len(data.groupby([subject, within]).size()) < n_subjects * n_levels:
        cells = pd.crosstab(data[subject], data[within])
        empty = [(s, lvl) for s, row in cells.iterrows() for lvl, n in row.items() if n == 0]
        shown = ", ".join(f"{s!r} at {lvl!r}" for s, lvl in empty[:10])
        raise StatisticsError(
            f"unbalanced design: no {value} for {shown}; every {subject} needs every {within}"
        )
    # statsmodels and scipy.stats take ~1.5 s to import: only the functions that use them do
    # (a job reading trials needs neither; decision 0141)
    from scipy import stats
    from statsmodels.stats.anova import AnovaRM

    frame = data[[subject, within, value]].astype({within: str})
    table = AnovaRM(frame, value, subject, within=[within], aggregate_func="mean").fit()
    row = table.anova_table.iloc[0]
    F, df_num, df_den = float(row["F Value"]), float(row["Num DF"]), float(row["Den DF"])
    cells = frame.groupby([subject, within])[value].mean().unstack().to_numpy()
    eps = greenhouse_geisser(cells)
    return AnovaResult(
        F=F, p=float(row["Pr > F"]), df_num=df_num, df_den=df_den, n_subjects=n_subjects,
        n_levels=n_levels, epsilon_gg=eps, p_gg=float(stats.f.sf(F, eps * df_num, eps * df_den)),
    )


def greenhouse_geisser(cells: np.ndarray) -> float:
    """Greenhouse-Geisser epsilon of a subjects x levels table of cell means.

    ``epsilon = (sum l)^2 / ((k - 1) sum l^2)`` with ``l`` the eigenvalues of the
    double-centred covariance of the k levels: 1 when the covariance is spherical, 1 / (k - 1)
    when all variation lies along one contrast. NaN when the levels do not vary within
    subjects at all.

    Parameters
    ----------
    cells : ndarray
        Subjects x levels table of cell means (2-D).

    """
    cells = np.asarray(cells, float)
    k = cells.shape[1]
    centre = np.eye(k) - 1.0 / k
    S = centre @ np.cov(cells, rowvar=False) @ centre
    trace, trace_sq = np.trace(S), np.trace(S @ S)
    return float(trace**2 / ((k - 1) * trace_sq)) if trace_sq > 0 else float("nan")


def huynh_feldt(cells: np.ndarray) -> float:
    """Huynh-Feldt epsilon of a subjects x levels table of cell means.

    ``epsilon = (n (k - 1) e_gg - 2) / ((k - 1) (n - 1 - (k - 1) e_gg))``, capped at 1, with
    ``e_gg`` the Greenhouse-Geisser epsilon (:func:`greenhouse_geisser`), n subjects and k
    levels (one group: Lecoutre's correction of the formula changes nothing). Less
    conservative than Greenhouse-Geisser when the covariance is near spherical.

    Parameters
    ----------
    cells : ndarray
        Subjects x levels table of cell means (2-D).

    """
    cells = np.asarray(cells, float)
    n, k = cells.shape
    gg = greenhouse_geisser(cells)
    den = (k - 1) * (n - 1 - (k - 1) * gg)
    if not np.isfinite(gg) or den <= 0:
        return float("nan") if not np.isfinite(gg) else 1.0
    return float(min(1.0, (n * (k - 1) * gg - 2) / den))


def fit_linear(
    x: np.ndarray,
    y: np.ndarray,
    *,
    names: Sequence[str] = ("slope", "intercept"),
    units: Sequence[str] = ("", ""),
    confidence: float = 0.95,
) -> Fit:
    """Ordinary least squares ``y = slope * x + intercept`` with t-based confidence intervals.

    Parameters
    ----------
    x, y : array_like
        Regressor and response, one point each.
    names, units : sequence of str
        Names and units of (slope, intercept) as Table 2 prints them.
    confidence : float
        Confidence level of the intervals.

    Returns
    -------
    Fit
        ``r2`` is NaN when ``y`` is constant.

    """
    import statsmodels.api as sm

    x, y = _points(x, y, 3)
    res = sm.OLS(y, sm.add_constant(x)).fit()
    ci = res.conf_int(alpha=1.0 - confidence)
    order = (1, 0)  # statsmodels orders (intercept, slope)
    params = tuple(
        Parameter(n, float(res.params[i]), float(ci[i, 0]), float(ci[i, 1]), u)
        for n, u, i in zip(names, units, order, strict=True)
    )
    r2 = float(res.rsquared) if np.ptp(y) > 0 else float("nan")  # undefined for constant y
    return Fit("linear", params, r2, int(x.size), confidence)


def sigmoid(
    x: np.ndarray, low: float, high: float, mid: float, slope: float
) -> np.ndarray:
    """Rising four-parameter logistic ``low + (high - low) / (1 + 10**((mid - x) * slope))``.

    Parameters
    ----------
    x : ndarray
        Condition values (log10 Hz or Hz, as fitted).
    low : float
        Lower plateau ``B_lowf``.
    high : float
        Upper plateau ``B_highf``.
    mid : float
        Midpoint ``f_bar``, in the unit of ``x``.
    slope : float
        Steepness ``B_slope`` per unit of ``x``.

    """
    with np.errstate(over="ignore"):  # 10**large = inf gives the plateau ``low``, as it should
        return low + (high - low) / (1.0 + np.power(10.0, (mid - np.asarray(x, float)) * slope))


def fit_sigmoid(
    x: np.ndarray,
    y: np.ndarray,
    *,
    names: Sequence[str] = ("low", "high", "mid", "slope"),
    units: Sequence[str] = ("", "", "", ""),
    confidence: float = 0.95,
) -> Fit:
    """Least-squares fit of :func:`sigmoid` with intervals from the covariance and t quantiles.

    The interval of each parameter is ``estimate +- t(1 - a/2, n - 4) * se`` with ``se`` from
    the diagonal of scipy's ``curve_fit`` covariance (scaled by the residual variance). Start
    values come from the data: the mean responses at the lowest and highest x, the x where the
    level means cross half-way, and a transition spanning half the x range.

    Parameters
    ----------
    x, y : array_like
        Regressor and response, one point each (at least three distinct x).
    names, units : sequence of str
        Names and units of (low, high, mid, slope) as Table 2 prints them.
    confidence : float
        Confidence level of the intervals.

    Returns
    -------
    Fit
        With ``slope > 0``; an interval is NaN (with a warning) where the covariance is not
        finite, i.e. the data do not determine that parameter.

    Raises
    ------
    StatisticsError
        Too few points or distinct x, or the fit does not converge.

    """
    from scipy import optimize, stats

    x, y = _points(x, y, 5)
    levels = np.unique(x)
    if levels.size < 3:
        raise StatisticsError(f"a sigmoid needs >= 3 distinct x, got {levels.size}")
    means = np.array([y[x == v].mean() for v in levels])
    low, high = means[0], means[-1]
    half = 0.5 * (low + high)
    rising = means if high >= low else means[::-1]
    xs = levels if high >= low else levels[::-1]
    mid = float(np.interp(half, np.maximum.accumulate(rising), xs))
    slope = 2 * np.log10(9.0) / (0.5 * (levels[-1] - levels[0]))
    p0 = [low, high, mid, slope if high >= low else -slope]
    popt, pcov = _curve_fit(x, y, p0)
    if popt[3] < 0:  # the same curve, written with slope > 0
        popt, pcov = _curve_fit(x, y, [popt[1], popt[0], popt[2], -popt[3]])
    dof = x.size - 4
    se = np.sqrt(np.diag(pcov))
    if not np.all(np.isfinite(se)):
        warnings.warn(
            "sigmoid covariance is not finite: the data do not determine every parameter",
            optimize.OptimizeWarning, stacklevel=2,
        )
    half_width = stats.t.ppf(0.5 + confidence / 2, dof) * se
    resid = y - sigmoid(x, *popt)
    r2 = 1.0 - float(resid @ resid) / float(((y - y.mean()) ** 2).sum())
    params = tuple(
        Parameter(n, float(p), float(p - h), float(p + h), u)
        for n, u, p, h in zip(names, units, popt, half_width, strict=True)
    )
    return Fit("sigmoid", params, r2, int(x.size), confidence)


def _curve_fit(x: np.ndarray, y: np.ndarray, p0: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    from scipy import optimize

    try:
        with warnings.catch_warnings():
            # 10**large overflows to inf while the optimizer probes, and a singular covariance
            # is reported once by fit_sigmoid.
            warnings.simplefilter("ignore", RuntimeWarning)
            warnings.simplefilter("ignore", optimize.OptimizeWarning)
            popt, pcov = optimize.curve_fit(sigmoid, x, y, p0=p0, maxfev=20000)
    except RuntimeError as exc:
        raise StatisticsError(f"sigmoid fit did not converge: {exc}") from None
    return popt, np.asarray(pcov, float)


def _points(x: np.ndarray, y: np.ndarray, minimum: int) -> tuple[np.ndarray, np.ndarray]:
    x, y = np.asarray(x, float).ravel(), np.asarray(y, float).ravel()
    if x.shape != y.shape:
        raise StatisticsError(f"x and y differ in length ({x.size} vs {y.size})")
    if x.size < minimum or not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise StatisticsError(f"need >= {minimum} finite points, got {x.size}")
    return x, y
