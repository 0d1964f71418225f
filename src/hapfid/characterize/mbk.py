"""The optimal mass-damper-spring model of an impedance (paper eq. 9-11).

The optimal model of a system impedance ``Z_sys`` minimizes the ADE of
``Z_MBK = M jw + B + K / (jw)`` against ``Z_sys`` subject to ``M, B, K >= 0``.
``fit_mbk`` minimizes exactly ``ade(Z_MBK, Z_sys, ...)`` (eq. 8 divides by the reference,
eq. 9 by the system), and the returned ``MBKFit.ade`` is that value.

The convex program
------------------
With quadrature weights ``q_i`` the objective is ``sum_i c_i |Z_MBK(jw_i) - Z_i| / rho_i``
with ``c_i = q_i W_i rho_i / ((w2 - w1) |Z_i|)`` and any row scale ``rho_i > 0``: a weighted
sum of Euclidean norms of 2-vectors affine in ``(M, B, K)`` -- a second-order cone program.
:class:`MBKProblem` can hold the data as cvxpy Parameters (DPP), compiled once per grid size
and re-solved for every scene of a sweep, or rebuild from constants (the measured faster
default; see its docstring). The variables are scaled
(``M = S_M x_M`` etc., each ``S`` the ``q W``-weighted mean of ``|Z|/w``, ``|Z|`` and
``|Z| w`` respectively) so that all three are
of order one although M in kg and K in N/m differ by up to 1e7.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Literal

import numpy as np

from ..exceptions import CharacterizationError, SolverFallbackWarning

if TYPE_CHECKING:
    import cvxpy as cp
from ..scene import Scene
from ..theory import closed_loop_impedance
from .distortion import ade
from .quadrature import (
    Rule,
    Spacing,
    Weight,
    _check_band,
    _check_impedance,
    _check_omega,
    _weight_name,
    characterization_grid,
    quadrature_weights,
    weight_values,
)

__all__ = [
    "DEFAULT_SOLVERS",
    "DEFAULT_TOL",
    "MBKFit",
    "MBKProblem",
    "characterize_scene",
    "fit_mbk",
    "fit_warnings",
    "mbk_impedance",
]

#: Solvers tried in order: Clarabel (interior point, accurate), then SCS (first order).
DEFAULT_SOLVERS: tuple[str, ...] = ("CLARABEL", "SCS")
#: Solver tolerance (gap and feasibility); chosen from benchmarks/characterize_cost.py.
DEFAULT_TOL: float = 1e-10
_ACCEPTED = ("optimal",)  # cvxpy.OPTIMAL
_FREE = 1e6  # bound on a scaled variable (scaled optima are of order one)
_RETRY_FACTOR = 100.0  # a solver that stalls at tol is retried once at this multiple


def mbk_impedance(M: float, B: float, K: float, omega: np.ndarray) -> np.ndarray:
    """``Z_MBK(jw) = M jw + B + K / (jw)`` (eq. 11) in N s/m.

    Parameters
    ----------
    M : float
        Mass in kg.
    B : float
        Damping in N s/m.
    K : float
        Stiffness in N/m.
    omega : ndarray
        Angular frequencies in rad/s (> 0).

    """
    s = 1j * np.asarray(omega, dtype=float)
    return M * s + B + K / s


@dataclass(frozen=True, repr=False)
class MBKFit:
    """The optimal mass-damper-spring model of an impedance (paper eq. 9-11).

    Attributes
    ----------
    M_kg, B_Ns_per_m, K_N_per_m : float
        The model's mass, damping and stiffness (all >= 0).
    ade : float
        The achieved Average Distortion Error of the model against the system.
    solver : str
        The solver that produced the fit (a fallback if the first failed).
    status : str
        That solver's status (always ``"optimal"``: anything else raises).
    solve_time_s : float
        Wall time of the solve (including compilation the first time a problem is used).
    weight, band, rule, n_points
        The settings of the fit, for provenance.
    terms : str
        The model's terms (``"MBK"``; ``"BK"`` or ``"MB"`` for the restricted models).
    tol : float
        The solver tolerance the fit was obtained at (the requested one, or the retry).
    attempts : tuple of (solver@tolerance, status)
        Every attempt, in order.
    ade_lower_bound : float
        A certified lower bound on the optimal ADE (weak duality, from the solver's dual
        solution projected onto the dual feasible set): the fit is within
        ``ade - ade_lower_bound`` of the best possible model. NaN if no bound was found.
    polish : str
        Which candidate was best: ``"solver"`` (the cone program's solution),
        ``"least_squares"`` (the weighted least-squares fit) or ``"irls"`` (reweighted
        least squares from the better of the two).
    ranges : tuple of (float, float)
        How well the data determine each parameter: for M, B and K (kg, N s/m, N/m) the
        interval of its values whose best model (the others refitted) has an ADE within
        ``range_tol`` of ``ade``, the larger of the certificate's slack and the ADE's
        quadrature error (:func:`hapfid.characterize.ranges.parameter_ranges`;
        ``(0, 0)`` for a term the model lacks). Empty unless asked for (``fit_mbk(...,
        ranges=True)``). A wide range beside a point means the ADE is flat in that parameter:
        the point is one of many equally good answers.
    range_tol : float
        The ADE tolerance of ``ranges`` (NaN when they were not computed).

    """

    M_kg: float
    B_Ns_per_m: float
    K_N_per_m: float
    ade: float
    solver: str
    status: str
    solve_time_s: float
    weight: str
    band: tuple[float, float]
    rule: str
    n_points: int
    terms: str = "MBK"
    tol: float = DEFAULT_TOL
    attempts: tuple[tuple[str, str], ...] = field(default=())
    ade_lower_bound: float = float("nan")
    polish: str = "solver"
    ranges: tuple[tuple[float, float], ...] = field(default=())
    range_tol: float = float("nan")

    @property
    def params(self) -> tuple[float, float, float]:
        """``(M, B, K)`` in kg, N s/m, N/m."""
        return self.M_kg, self.B_Ns_per_m, self.K_N_per_m

    def impedance(self, omega: np.ndarray) -> np.ndarray:
        """The model impedance ``Z_MBK(jw)`` at ``omega`` (rad/s).

        Parameters
        ----------
        omega : ndarray
            Angular frequencies in rad/s.

        """
        return mbk_impedance(*self.params, omega)

    def as_dict(self) -> dict[str, Any]:
        """Plain mapping of the fit (for tables and provenance)."""
        return {
            "M_kg": self.M_kg, "B_Ns_per_m": self.B_Ns_per_m, "K_N_per_m": self.K_N_per_m,
            "ade": self.ade, "solver": self.solver, "status": self.status,
            "solve_time_s": self.solve_time_s, "weight": self.weight,
            "band_rad_s": list(self.band), "rule": self.rule, "n_points": self.n_points,
            "terms": self.terms, "tol": self.tol, "ade_lower_bound": self.ade_lower_bound,
            "polish": self.polish, "ranges": [list(r) for r in self.ranges],
            "range_tol": self.range_tol,
        }

    #: Unit of each column of :meth:`to_frame` (``""``: dimensionless; None: text).
    FRAME_UNITS: ClassVar[dict[str, str | None]] = {
        "M_kg": "kg", "B_Ns_per_m": "N s/m", "K_N_per_m": "N/m", "ade": "",
        "ade_lower_bound": "", "band_min_rad_s": "rad/s", "band_max_rad_s": "rad/s",
        "n_points": "", "weight": None, "rule": None, "terms": None, "solver": None,
        "status": None, "tol": "", "polish": None, "solve_time_s": "s", "attempts": None,
        "M_min_kg": "kg", "M_max_kg": "kg", "B_min_Ns_per_m": "N s/m",
        "B_max_Ns_per_m": "N s/m", "K_min_N_per_m": "N/m", "K_max_N_per_m": "N/m",
        "range_tol": "",
    }

    def to_frame(self) -> Any:
        """The fit as a one-row table; ``pd.concat`` of several is a table of fits.

        Returns
        -------
        pandas.DataFrame
            The model (``M_kg``, ``B_Ns_per_m``, ``K_N_per_m``), its ADE and certified lower
            bound, the band (``band_min_rad_s``, ``band_max_rad_s``), the settings and the
            parameters' ranges within ``range_tol`` (``M_min_kg`` ... ``K_max_N_per_m``, NaN
            when not computed); units in the names and in ``frame.attrs["units"]``.
            ``attempts`` is JSON text.
            :meth:`from_frame` of it (or of its parquet file) gives the fit back exactly.

        """
        from .._frames import dumps, frame

        lo, hi = self.band
        row = {
            "M_kg": [self.M_kg], "B_Ns_per_m": [self.B_Ns_per_m], "K_N_per_m": [self.K_N_per_m],
            "ade": [self.ade], "ade_lower_bound": [self.ade_lower_bound],
            "band_min_rad_s": [float(lo)], "band_max_rad_s": [float(hi)],
            "n_points": [int(self.n_points)], "weight": [self.weight], "rule": [self.rule],
            "terms": [self.terms], "solver": [self.solver], "status": [self.status],
            "tol": [float(self.tol)], "polish": [self.polish],
            "solve_time_s": [float(self.solve_time_s)],
            "attempts": [dumps([list(a) for a in self.attempts])],
        }
        ranges = self.ranges or ((math.nan, math.nan),) * 3
        for (lo, hi), name in zip(ranges, ("M_{}_kg", "B_{}_Ns_per_m", "K_{}_N_per_m"),
                                  strict=True):
            row[name.format("min")], row[name.format("max")] = [float(lo)], [float(hi)]
        row["range_tol"] = [float(self.range_tol)]
        return frame(row, self.FRAME_UNITS)

    @classmethod
    def from_frame(cls, frame: Any) -> list[MBKFit]:
        """The fits of a :meth:`to_frame` table (one per row).

        Parameters
        ----------
        frame : pandas.DataFrame
            Rows written by :meth:`to_frame` (extra columns are ignored).

        Returns
        -------
        list of MBKFit

        """
        import json

        return [
            cls(M_kg=float(r.M_kg), B_Ns_per_m=float(r.B_Ns_per_m), K_N_per_m=float(r.K_N_per_m),
                ade=float(r.ade), solver=str(r.solver), status=str(r.status),
                solve_time_s=float(r.solve_time_s), weight=str(r.weight),
                band=(float(r.band_min_rad_s), float(r.band_max_rad_s)), rule=str(r.rule),
                n_points=int(r.n_points), terms=str(r.terms), tol=float(r.tol),
                attempts=tuple(tuple(a) for a in json.loads(r.attempts)),
                ade_lower_bound=float(r.ade_lower_bound), polish=str(r.polish),
                **_ranges_of(r))
            for r in frame.itertuples(index=False)
        ]

    def _summary(self) -> list[tuple[str, str]]:
        from .._frames import quantity

        lo, hi = self.band
        gap = self.ade - self.ade_lower_bound
        determined = [] if not self.ranges else [(
            f"within ADE + {quantity(self.range_tol, '', 2)}",
            ", ".join(f"{t} {quantity(a)}-{quantity(b, u)}" for t, u, (a, b)
                      in zip("MBK", ("kg", "N s/m", "N/m"), self.ranges, strict=True)
                      if t in self.terms))]
        return [
            ("model", f"M = {quantity(self.M_kg, 'kg')}, B = {quantity(self.B_Ns_per_m, 'N s/m')}"
                      f", K = {quantity(self.K_N_per_m, 'N/m')} ({self.terms})"),
            ("ADE", f"{quantity(self.ade)} (certified gap {quantity(gap, '', 2)})"),
            ("band", f"{quantity(lo)}-{quantity(hi, 'rad/s')}, {self.n_points} points, "
                     f"{self.weight} weight, {self.rule}"),
            ("solver", f"{self.solver} ({self.status}, {self.polish})"),
            *determined,
        ]

    def __repr__(self) -> str:
        return "MBKFit(" + "; ".join(f"{k} {v}" for k, v in self._summary()) + ")"

    def _repr_html_(self) -> str:
        from .._frames import summary_html

        return summary_html("MBKFit (optimal mass-damper-spring)", self._summary())


def _ranges_of(row: Any) -> dict[str, Any]:
    # the ranges of a to_frame row (absent from frames written before they existed)
    names = ("M_{}_kg", "B_{}_Ns_per_m", "K_{}_N_per_m")
    values = [tuple(float(getattr(row, n.format(e), math.nan)) for e in ("min", "max"))
              for n in names]
    if all(math.isnan(v) for pair in values for v in pair):
        return {}
    return {"ranges": tuple(values), "range_tol": float(getattr(row, "range_tol", math.nan))}


class MBKProblem:
    """The fit of eq. 9-11 as a cvxpy problem for grids of ``n_points`` frequencies.

    With ``dpp=True`` the problem is built once with cvxpy Parameters (DPP) and compiled at
    its first solve; later solves only set Parameter values. With ``dpp=False`` (default) it
    is rebuilt from constants at every solve. Compiling the DPP problem costs memory that
    grows with ``n^2`` (cvxpy's parameter map holds about ``6 n^2`` indices) while a solve
    costs about the same either way, so the default is ``dpp=False``; the DPP form is kept
    for solvers or problem sizes where canonicalization dominates. The measured timings are
    in docs/decisions/0013 (one place, so they cannot disagree).

    Parameters
    ----------
    n_points : int
        Grid size the problem is built for.
    dpp : bool, optional
        Build once with Parameters (compiled at the first solve) instead of per solve.

    """

    def __init__(self, n_points: int, dpp: bool = False) -> None:
        n = int(n_points)
        if n < 2:
            raise CharacterizationError(f"n_points = {n_points}: give at least 2 grid points")
        self.n_points = n
        self.dpp = bool(dpp)
        self._params: dict[str, cp.Parameter] = {}
        if self.dpp:
            cp = _cvxpy()
            self._params = {
                name: cp.Parameter(size, nonneg=name in ("cost", "upper"), name=name)
                for name, size in _DATA_SIZES(n).items()
            }
            self.problem, self._x = _formulate(self._params)

    def solve(
        self,
        Z: np.ndarray,
        omega: np.ndarray,
        weight: Weight = "linear",
        band: tuple[float, float] | None = None,
        rule: Rule = "trapezoid",
        *,
        terms: str = "MBK",
        solvers: Sequence[str] = DEFAULT_SOLVERS,
        tol: float = DEFAULT_TOL,
    ) -> MBKFit:
        """Fit the optimal MBK model to ``Z`` on ``omega``; see :func:`fit_mbk`.

        Parameters
        ----------
        Z : ndarray of complex
            Impedance to characterize at ``omega`` (N s/m), as many points as the problem was built
            for.
        omega : ndarray
            Strictly increasing angular frequencies in rad/s.
        weight : {"linear", "log", "per_decade"} or callable, optional
            The ADE weight W(w); see :func:`fit_mbk`.
        band : tuple of float, optional
            ``(w1, w2)`` in rad/s (default: the whole grid).
        rule : {"trapezoid", "log_trapezoid"}, optional
            Quadrature of the ADE integral.
        terms : str, optional
            Terms of the model, a subset of ``"MBK"`` (``"BK"``: damping + stiffness).
        solvers : sequence of str, optional
            cvxpy solvers tried in order.
        tol : float, optional
            Requested solver tolerance (retried once at 100x if it stalls).

        """
        if not terms or set(terms) - set("MBK") or len(set(terms)) != len(terms):
            raise CharacterizationError(
                f"terms = {terms!r}: give the model's terms as letters of 'MBK' (e.g. 'BK')"
            )
        w = _check_omega(omega)
        if w.size != self.n_points:
            raise CharacterizationError(
                f"this MBKProblem was built for {self.n_points} points, got {w.size} "
                "(build one per grid size, or use fit_mbk)"
            )
        Z = _check_impedance(Z, w, "Z", nonzero=True)
        w1, w2 = (w[0], w[-1]) if band is None else _check_band(band)
        p = quadrature_weights(w, (w1, w2), rule) * weight_values(weight, w) / (w2 - w1)
        if not np.any(p > 0):
            raise CharacterizationError(
                f"weight {_weight_name(weight)!r} is zero on the whole band ({w1:.4g}, "
                f"{w2:.4g}) rad/s: nothing to fit (the log weight is zero below 1 rad/s)"
            )
        # The solver sees the ADE relative to the zero model's (whose ADE is sum(p)): its
        # objective starts at 1 whatever the weight and band, so its tolerances mean the same
        # thing for a per-decade weight over ten decades (sum(p) ~ 1e-6) as for a linear one.
        p_total = float(p.sum())
        p = p / p_total
        # Variable scales: the (q W)-weighted means of |Z|/w, |Z| and |Z| w, so that each
        # scaled variable is of order one at the optimum.
        mag = np.abs(Z)
        scale = np.array([p @ (mag / w), p @ mag, p @ (mag * w)])
        # Row scale rho: a smooth envelope of |Z| that never vanishes. The rows then hold
        # data of order one and the relative-error weight rho / |Z| -- huge at a near-zero
        # of Z -- sits in the objective's cost vector, not in the constraint matrix.
        rho = np.maximum(scale[0] * w + scale[2] / w, scale[1])
        upper = np.array([_FREE if t in terms else 0.0 for t in "MBK"])
        data = {
            "cost": p * rho / mag, "a_M": w * scale[0] / rho, "a_B": scale[1] / rho,
            "a_K": scale[2] / (w * rho), "y_re": Z.real / rho, "y_im": Z.imag / rho,
            "upper": upper,
        }
        if self.dpp:
            for name, value in data.items():
                self._params[name].value = value
        else:
            self.problem, self._x = _formulate(data)
        attempts: list[tuple[str, str]] = []
        start = time.perf_counter()
        # Each solver at tol, then at _RETRY_FACTOR * tol (an interior-point method can stall
        # just short of a very tight gap: measured on one Fig. 8 case at 1e-10).
        ladder = [(solver, t) for solver in solvers for t in (tol, _RETRY_FACTOR * tol)]
        for solver, t in ladder:
            status = self._try(solver, t)
            attempts.append((f"{solver}@{t:.0e}", status))
            if status in _ACCEPTED:
                used_solver, used_tol = solver, t
                break
        else:
            raise CharacterizationError(
                "MBK fit failed: no solver reached an optimal solution "
                f"({', '.join(f'{s}: {st}' for s, st in attempts)}); check Z for non-finite "
                "or extreme values, or loosen tol"
            )
        elapsed = time.perf_counter() - start
        if len(attempts) > 1:
            warnings.warn(
                f"MBK fit: {attempts[0][0]} ended '{attempts[0][1]}'; result from "
                f"{attempts[-1][0]} (solver@tolerance)",
                SolverFallbackWarning,
                stacklevel=3,
            )
        x = np.clip(self._x.value, 0.0, upper)
        if np.any(x >= 0.999 * _FREE):
            raise CharacterizationError(
                f"MBK fit hit the scaled variable bound {_FREE:g} (scaled M, B, K = {x}); "
                "the impedance is far from any mass-damper-spring on this band"
            )
        lower = _dual_bound(self.problem, data, x, p_total)
        # Polish: the cone program's answer, the weighted least-squares fit and reweighted
        # least squares from the better one; the lowest ADE (recomputed by `ade`) wins, so
        # a solver that stopped short (measured: B off by 99 % on an exact MBK over ten
        # decades) cannot leave a worse model than plain least squares finds.
        objective = lambda params: ade(mbk_impedance(*params, w), Z, w, weight, (w1, w2), rule)  # noqa: E731
        best = ("solver", x * scale, objective(x * scale))
        for name, cand in _polish(Z, w, p, upper > 0, best[1]):
            value = objective(cand)
            if value < best[2]:
                best = (name, cand, value)
        polish, params, achieved = best
        M, B, K = (float(v) for v in params)
        fit = MBKFit(
            M_kg=M, B_Ns_per_m=B, K_N_per_m=K, ade=achieved, solver=used_solver, tol=used_tol,
            status=attempts[-1][1], solve_time_s=elapsed, weight=_weight_name(weight),
            band=(float(w1), float(w2)), rule=rule, n_points=self.n_points, terms=terms,
            attempts=tuple(attempts), ade_lower_bound=lower, polish=polish,
        )
        _check_certificate(fit, p_total, tol)
        return fit

    def _try(self, solver: str, tol: float) -> str:
        cp = _cvxpy()
        try:
            # No warm start: cvxpy would update the previous Clarabel solver in place, which
            # keeps that data's equilibration and loses accuracy on the next scene (measured:
            # 7e-7 relative ADE suboptimality on a 1e-3..1e5 rad/s band after other solves).
            self.problem.solve(solver=solver, warm_start=False, **_solver_options(solver, tol))
        except cp.error.SolverError as exc:
            return f"error: {exc}".splitlines()[0]
        if self._x.value is None or not np.all(np.isfinite(self._x.value)):
            return f"{self.problem.status} (no finite solution)"
        return str(self.problem.status)


def _dual_bound(problem: cp.Problem, data: Mapping[str, Any], x: np.ndarray,
                p_total: float) -> float:
    """A lower bound on the optimal ADE from the solver's duals (weak duality), in ADE units.

    For any ``z_i`` with ``|z_i| <= c_i``: ``sum c_i |A_i x - y_i| >= sum z_i.y_i - g.x`` with
    ``g = sum A_i^T z_i``, so the optimum is at least ``sum z_i.y_i - sum_j ub_j max(g_j, 0)``
    over any box ``0 <= x <= ub`` that holds every optimum. The box comes from the
    objective at the solution: a row with cost ``c_i`` and residual ``<= F / c_i`` bounds
    ``x_B`` and (two rows together) ``x_M`` and ``x_K``.
    """
    try:
        duals = problem.constraints[0].dual_value
        v = np.asarray(duals[1], dtype=float)
    except (AttributeError, IndexError, TypeError, ValueError):
        return float("nan")
    c = np.asarray(data["cost"], dtype=float)
    a_m, a_b, a_k = (np.asarray(data[k], dtype=float) for k in ("a_M", "a_B", "a_K"))
    y = np.vstack([data["y_re"], data["y_im"]])
    F = float(c @ np.hypot(a_b * x[1] - y[0], a_m * x[0] - a_k * x[2] - y[1]))
    with np.errstate(divide="ignore", invalid="ignore"):
        e_re = np.where(c > 0, F / c + np.abs(y[0]), np.inf)
        e_im = np.where(c > 0, F / c + np.abs(y[1]), np.inf)
        ub_b = float(np.min(e_re / a_b))
        # Row i bounds the spring best (low frequency), row k the mass (high frequency).
        i = int(np.argmin(np.where(c > 0, e_im / a_k, np.inf)))
        k = int(np.argmin(np.where(c > 0, e_im / a_m, np.inf)))
        det = a_m[i] * a_k[k] - a_k[i] * a_m[k]
        if i == k or det == 0:
            ub_m = ub_k = np.inf
        else:  # x_M, x_K from rows i and k: |a_M x_M - a_K x_K| <= e in both
            ub_m = (abs(a_k[k]) * e_im[i] + abs(a_k[i]) * e_im[k]) / abs(det)
            ub_k = (abs(a_m[k]) * e_im[i] + abs(a_m[i]) * e_im[k]) / abs(det)
    ub = np.minimum([ub_m, ub_b, ub_k], np.asarray(data["upper"], dtype=float))
    best = float("nan")
    for sign in (1.0, -1.0):
        z = sign * v
        norm = np.hypot(z[0], z[1])
        z = z * np.where(norm > c, c / np.where(norm > 0, norm, 1.0), 1.0)  # |z_i| <= c_i
        g = np.array([z[1] @ a_m, z[0] @ a_b, -(z[1] @ a_k)])
        with np.errstate(invalid="ignore"):
            penalty = np.where(ub > 0, ub * np.maximum(g, 0.0), 0.0)
        value = float(z[0] @ y[0] + z[1] @ y[1] - penalty.sum())
        if np.isfinite(value) and not value <= best:
            best = value
    return max(best, 0.0) * p_total if np.isfinite(best) else float("nan")


def _polish(Z: np.ndarray, w: np.ndarray, p: np.ndarray, free: np.ndarray,
            start: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """Candidate models: nonnegative weighted least squares, then IRLS from the better."""
    from scipy.optimize import lsq_linear

    mag = np.abs(Z)
    # Rows of the relative error: Re (B - Re Z) / |Z|, Im (M w - K / w - Im Z) / |Z|.
    cols = np.zeros((2 * w.size, 3))
    cols[w.size :, 0], cols[: w.size, 1], cols[w.size :, 2] = w, 1.0, -1.0 / w
    target = np.r_[Z.real, Z.imag]
    norm = np.linalg.norm(cols / np.r_[mag, mag][:, None], axis=0)
    norm[norm == 0] = 1.0

    def weighted_fit(row_weight: np.ndarray) -> np.ndarray:
        sw = np.sqrt(np.r_[row_weight, row_weight]) / np.r_[mag, mag]
        A = (cols * sw[:, None])[:, free] / norm[free]
        if not np.all(np.isfinite(A)) or not A.size:
            return np.zeros(3)
        sol = lsq_linear(A, target * sw, bounds=(0.0, np.inf), method="bvls")
        out = np.zeros(3)
        out[free] = sol.x / norm[free]
        return out

    least = weighted_fit(p)
    candidates = [("least_squares", least)]
    x = least
    for _ in range(20):  # IRLS for sum p_i |r_i| / |Z_i|: weights p_i / |r_i|
        r = np.hypot(x[1] - Z.real, x[0] * w - x[2] / w - Z.imag) / mag
        floor = max(float(r.max()) * 1e-12, 1e-300)
        x = weighted_fit(p / np.maximum(r, floor))
    candidates.append(("irls", x))
    return candidates


def _check_certificate(fit: MBKFit, p_total: float, tol: float) -> None:
    """Warn when the fit's ADE is not certified near-optimal by the dual bound."""
    from ..exceptions import CharacterizationWarning

    slack = max(1e3 * tol, 1e-7) * p_total  # relative to the zero model's ADE
    if np.isnan(fit.ade_lower_bound) or fit.ade - fit.ade_lower_bound > slack:
        warnings.warn(
            f"MBK fit: ADE {fit.ade:.3g} is not certified optimal (dual lower bound "
            f"{fit.ade_lower_bound:.3g}; the zero model has ADE {p_total:.3g}); the parameters "
            "may be far from the best model's",
            CharacterizationWarning, stacklevel=4,
        )


def _DATA_SIZES(n: int) -> dict[str, int]:
    return {"cost": n, "a_M": n, "a_B": n, "a_K": n, "y_re": n, "y_im": n, "upper": 3}


def _cvxpy():
    """cvxpy, imported where a cone program is set up (about 1 s; the Newton path needs none)."""
    import cvxpy

    return cvxpy


def _formulate(data: Mapping[str, Any]) -> tuple[cp.Problem, cp.Variable]:
    # The SOC program of the module docstring, from Parameters (DPP) or from arrays.
    n = data["cost"].shape[0]
    cp = _cvxpy()
    x = cp.Variable(3, nonneg=True, name="scaled_MBK")
    re = cp.multiply(data["a_B"], x[1]) - data["y_re"]
    im = cp.multiply(data["a_M"], x[0]) - cp.multiply(data["a_K"], x[2]) - data["y_im"]
    t = cp.Variable(n, name="row_error")  # t_i >= |row i|: one second-order cone each
    cones = cp.SOC(t, cp.vstack([re, im]), axis=0)
    # Upper bounds: 0 removes a term (restricted models), _FREE leaves it unconstrained.
    return cp.Problem(cp.Minimize(data["cost"] @ t), [cones, x <= data["upper"]]), x


def _solver_options(solver: str, tol: float) -> dict[str, Any]:
    if solver == "CLARABEL":
        return {"tol_gap_abs": tol * 1e-3, "tol_gap_rel": tol, "tol_feas": tol, "max_iter": 200}
    if solver == "SCS":
        return {"eps_abs": tol, "eps_rel": tol, "max_iters": 200_000}
    return {}


def fit_mbk(
    Z: np.ndarray,
    omega: np.ndarray,
    weight: Weight = "linear",
    band: tuple[float, float] | None = None,
    rule: Rule = "trapezoid",
    *,
    terms: str = "MBK",
    solvers: Sequence[str] = DEFAULT_SOLVERS,
    tol: float = DEFAULT_TOL,
    problem: MBKProblem | None = None,
    method: Literal["auto", "newton", "cvxpy"] = "auto",
    ranges: bool = False,
) -> MBKFit:
    """The optimal mass-damper-spring model of a system impedance (paper eq. 9-11).

    Parameters
    ----------
    Z : ndarray of complex
        System impedance at ``omega`` (N s/m); finite and nonzero (it normalizes the error).
    omega : ndarray
        Strictly increasing, positive frequencies in rad/s covering ``band``.
    weight : {"linear", "log"} or callable
        Weighting function of eq. 9 (see :func:`weight_values`).
    band : (float, float), optional
        ``(w1, w2)`` in rad/s; default the whole grid.
    rule : {"trapezoid", "log_trapezoid"}
        Integration rule (see :func:`quadrature_weights`).
    terms : str
        Terms of the model: ``"MBK"`` (eq. 11), or a restriction such as ``"BK"`` (damping
        and stiffness, no mass) or ``"MB"`` (mass and damping, no stiffness) -- the best
        model of that form (the missing terms are zero).
    solvers : sequence of str
        cvxpy solvers tried in order until one reports ``optimal`` (default Clarabel, then
        SCS), each at ``tol`` and then at 100 ``tol``; any result but the first attempt's
        warns :class:`SolverFallbackWarning` and is recorded in ``MBKFit.attempts``.
    tol : float
        Solver tolerance (gap and feasibility).
    problem : MBKProblem, optional
        A problem to reuse (e.g. ``MBKProblem(n, dpp=True)`` for a compiled sweep); default
        one rebuilt from constants (the faster choice measured, see :class:`MBKProblem`).
    method : {"auto", "newton", "cvxpy"}
        ``"newton"``: the certified Newton solver of :mod:`hapfid.characterize.fast`
        (``solver == "hapfid-newton"``), handing the fit to cvxpy when its duality gap does
        not certify it (a normal outcome, recorded in ``MBKFit.attempts``, not warned).
        ``"cvxpy"``: the cone program (the reference). ``"auto"`` (default): Newton, unless
        ``problem``, ``solvers`` or ``tol`` is given (those configure cvxpy).
    ranges : bool
        Also compute each parameter's range within the fit's tolerance (``MBKFit.ranges``,
        :func:`hapfid.characterize.ranges.parameter_ranges`; a few dozen refits).

    Returns
    -------
    MBKFit

    Raises
    ------
    CharacterizationError
        On invalid input, or when no solver reaches an optimal solution (never a silent NaN).

    Warns
    -----
    CharacterizationWarning
        When ``Re Z < 0`` somewhere in the band (an active display: no model with
        ``M, B, K >= 0`` shows it) or a term of the model sits at its bound 0
        (:func:`fit_warnings` gives the messages without warning).

    """
    w = _check_omega(omega)
    if method not in ("auto", "newton", "cvxpy"):
        raise CharacterizationError(f"method = {method!r}: choose 'auto', 'newton' or 'cvxpy'")
    # The certified Newton solver (decision 0070) unless cvxpy is asked for by name, by a
    # problem to reuse or by a choice of solvers; it falls back to cvxpy when not certified.
    if method == "newton" or (method == "auto" and problem is None
                              and tuple(solvers) == DEFAULT_SOLVERS and tol == DEFAULT_TOL):
        from .fast import fit_mbk_batch

        Z = _check_impedance(Z, w, "Z", nonzero=True)
        fit = fit_mbk_batch(Z, w, weight, band, rule, terms=terms, solvers=solvers, tol=tol)[0]
    else:
        prob = problem if problem is not None else MBKProblem(w.size)
        fit = prob.solve(Z, w, weight, band, rule, terms=terms, solvers=solvers, tol=tol)
    _warn_if_misleading(fit, np.asarray(Z), w, weight, rule)
    if ranges:
        from .ranges import with_ranges

        fit = with_ranges(fit, Z, w, weight, rule, method=method)
    return fit


def fit_warnings(
    fit: MBKFit, Z: np.ndarray, omega: np.ndarray, weight: Weight = "linear",
    rule: Rule = "trapezoid",
) -> list[str]:
    """Why an optimal fit may mislead: ``Re Z < 0`` in its band, or a parameter at its bound.

    Parameters
    ----------
    fit : MBKFit
        The fit of ``Z``.
    Z : ndarray of complex
        The impedance that was fitted, at ``omega``.
    omega : ndarray
        Its frequencies in rad/s.
    weight, rule
        The fit's weighting function and integration rule (a bound is reported only when
        moving the parameter below 0 would lower this ADE: the bound is active).

    Returns
    -------
    list of str
        One message per finding (empty when there is nothing to say); :func:`fit_mbk` warns
        each as a :class:`~hapfid.exceptions.CharacterizationWarning`.

    """
    w = np.asarray(omega, dtype=float)
    re = np.real(np.asarray(Z, dtype=complex))
    inside = (w >= fit.band[0]) & (w <= fit.band[1])
    out = []
    if np.any(re[inside] < 0):
        from ..theory.passivity import energy_generating_bands

        bands = energy_generating_bands(Z[inside], w[inside])
        shown = ", ".join(f"{a:.4g}-{b:.4g}" for a, b in bands[:4])
        out.append(
            f"the impedance is active in the band: Re Z < 0 (ED = {re[inside].min():.4g} N s/m "
            f"at its lowest) on {shown} rad/s. No mass-damper-spring with M, B, K >= 0 renders "
            "negative damping, so the 'optimal' model hides it (B is held at >= 0); the display "
            "generates energy there (check `hapfid margin`)"
        )
    names = {"M": ("M_kg", "kg"), "B": ("B_Ns_per_m", "N s/m"), "K": ("K_N_per_m", "N/m")}
    if not inside.any():
        return out
    scale = {"M": np.abs(Z[inside] / w[inside]).mean(), "B": np.abs(Z[inside]).mean(),
             "K": np.abs(Z[inside] * w[inside]).mean()}
    for i, term in enumerate("MBK"):
        if term not in fit.terms:
            continue
        attr, unit = names[term]
        value = getattr(fit, attr)
        if value > 1e-6 * scale[term]:
            continue
        pushed = list(fit.params)
        pushed[i] = -1e-3 * scale[term]
        lower = ade(mbk_impedance(*pushed, w), Z, w, weight, fit.band, rule)
        if lower < fit.ade * (1 - 1e-9):
            out.append(
                f"{term} = {value:.3g} {unit} sits at its bound (>= 0) and the ADE falls below "
                f"{fit.ade:.4g} for {term} < 0: the best model needs a negative {term} on this "
                "band, so this fit is only the best of the physical (M, B, K >= 0) family"
            )
    return out


def _warn_if_misleading(fit: MBKFit, Z: np.ndarray, omega: np.ndarray, weight: Weight,
                        rule: Rule) -> None:
    from ..exceptions import CharacterizationWarning

    for message in fit_warnings(fit, Z, omega, weight, rule):
        warnings.warn(f"MBK fit: {message}", CharacterizationWarning, stacklevel=3)


def characterize_scene(
    scene: Scene,
    band: tuple[float, float],
    n_points: int,
    weight: Weight = "linear",
    *,
    model: Literal["continuous", "hybrid"] = "continuous",
    human_force: Literal["continuous", "held"] = "held",
    spacing: Spacing = "log",
    rule: Rule = "trapezoid",
    tol: float = DEFAULT_TOL,
    method: Literal["auto", "newton", "cvxpy"] = "auto",
    ranges: bool = False,
) -> MBKFit:
    """Optimal MBK model of a scene's theoretical closed-loop impedance over ``band``.

    Parameters
    ----------
    scene : Scene
        The display.
    band : (float, float)
        Characterization band in rad/s.
    n_points : int
        Grid size (see :func:`characterization_grid`).
    weight : {"linear", "log"} or callable
        The weighting function (see :func:`weight_values`).
    model : {"continuous", "hybrid"}
        Impedance model (see :func:`hapfid.closed_loop_impedance`).
    human_force : {"continuous", "held"}
        Hybrid model only: how the exogenous force enters.
    spacing, rule, tol
        Grid spacing, integration rule and solver tolerance.
    method : {"auto", "newton", "cvxpy"}
        The solver (see :func:`fit_mbk`).
    ranges : bool
        Also compute each parameter's range within the fit's tolerance (see :func:`fit_mbk`).

    """
    omega = characterization_grid(band, n_points, spacing)
    kwargs = {"human_force": human_force} if model == "hybrid" else {}
    Z = closed_loop_impedance(scene, omega, model, **kwargs)
    return fit_mbk(Z, omega, weight, band, rule, tol=tol, method=method, ranges=ranges)
