"""A certified Newton solver for the optimal MBK model, vectorized over scenes.

The problem
-----------
:mod:`~hapfid.characterize.mbk` states the fit of eq. 9-11 on scaled variables
``x = (x_M, x_B, x_K)``, ``0 <= x <= U`` (``U_j = 0`` removes a term), as

    minimize  f(x) = sum_i c_i ||r_i(x)||,   r_i = (a_B x_B - y_re,  a_M x_M - a_K x_K - y_im)

whose value is the ADE of the model. It has 3 variables and one cone per frequency, so a
general-purpose conic solver spends most of its time on bookkeeping. Here it is solved for
``S`` scenes at once with numpy:

Smoothing and Newton
    ``f`` is non-smooth where a residual vanishes (an exact MBK impedance has every residual 0
    at the optimum; a near-zero of ``Z`` pins the model to ``Z`` there). Each stage minimizes
    the smoothed ``f_d(x) = sum_i c_i (sqrt(||r_i||^2 + (d m_i)^2) - d m_i)``, with ``m_i =
    |Z_i| / rho_i`` the residual's natural size (so ``d`` is a relative-error smoothing), by a
    projected Newton method: variables at the bound 0 whose gradient pushes them out stay
    fixed, the others take the Newton step of the 3x3 (or smaller) system, with a projected
    Armijo backtracking. ``d`` falls from 1e-3 by a factor 100 per stage once the step is
    below a tenth of ``d``; the starting point is the relative least-squares fit.
Certificate
    The dual of ``min_{0 <= x <= U} sum_i c_i ||A_i x - y_i||`` is
    ``max_{||u_i|| <= c_i}  -sum_i u_i.y_i + sum_j U_j min(0, (sum_i A_i^T u_i)_j)``. The
    smoothed gradient's weights ``u_i = c_i r_i / sqrt(||r_i||^2 + (d m_i)^2)`` are always
    dual feasible, so ``gap = f(x) - D(u) >= f(x) - f*`` bounds the suboptimality of the
    returned ``x`` rigorously (up to rounding). A fit is *certified* when ``gap <= rtol f +
    atol F`` (``F = sum_i c_i m_i``, the ADE of the zero model; defaults those of the cvxpy
    path's Clarabel tolerances). :func:`hapfid.characterize.fit_mbk` falls back to cvxpy for
    every scene that is not certified.

Compiled fit
    With numba installed (the optional ``fast`` extra) the whole fit runs compiled, scene by
    scene (:mod:`._newton_kernel`: the rows, the start, the stages and, at every stage end,
    the same constructed dual point certified in double-double arithmetic with an a-priori
    bound on its own rounding, so its lower bound is rigorous). A scene it leaves uncertified
    is re-run by the numpy iteration (whose certificate holds the dual point in
    ``np.longdouble``) before cvxpy. Without numba the numpy iteration and the longdouble
    certificate run alone; where ``np.longdouble`` is plain double that certificate refuses
    every fit (cvxpy then fits them all).

The choices and their measurements are in docs/decisions/0070-0072 and 0120-0122.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import CharacterizationError
from .quadrature import (
    Rule,
    Weight,
    _check_band,
    _check_omega,
    _weight_name,
    quadrature_weights,
    weight_values,
)

__all__ = [
    "GAP_ATOL",
    "GAP_RTOL",
    "SOLVER_NAME",
    "BatchFit",
    "fit_mbk_batch",
    "solve_batch",
]

#: Name recorded in ``MBKFit.solver`` for a certified fit of this module.
SOLVER_NAME = "hapfid-newton"
#: Certificate: relative duality gap (of the ADE) a fit must reach (cvxpy path: tol_gap_rel).
GAP_RTOL = 1e-10
#: Certificate: absolute gap, as a fraction of the zero model's ADE ``F`` (the ADE's full
#: scale). Near a zero optimum the iterate itself is only good to ~1e-12 F on some CPUs
#: (measured), so a verdict at 1e-13 F was decided by last-ulp rounding; 1e-10 F sits 100x
#: above that floor on every path and dispatch measured (decision 0144).
GAP_ATOL = 1e-10
# The iteration stops (and the compiled path retries with numpy) at these stricter gaps,
# unchanged, so the fits the verdict's tolerance admits are the same points as before.
_STOP_RTOL = 1e-10
_STOP_ATOL = 1e-13
_FREE = 1e6  # upper bound on a scaled variable, as in the cvxpy path
_DELTA0 = 1e-3  # first relative smoothing
_DELTA_MIN = 1e-15  # last relative smoothing
_DELTA_FACTOR = 1e-3
_GAP_FROM = 1e-8  # the gap is computed only at stages this smooth or smoother
_MAX_ITER = 80  # Newton iterations over all stages
_STAGE_ITER = 12  # Newton iterations of one smoothing stage
_USE_COMPILED = True  # the compiled fit when numba is installed (double-double certificate)
_CHUNK = 256  # scenes per vectorized chunk (measured: 500 scenes at once 1.5x faster than 2000)
_TARGET_RTOL = 1e-13  # internal target gap (stop early once reached at a converged stage)
# The dual point's smoothing, chosen for the certificate rather than inherited from the
# iteration's last stage: near a zero optimum (residuals ~1e-7 of |Z|) the last stage's
# smoothing (1e-15) gives a dual 1e6x worse than one at ~1e-11 (decision 0144).
_SCAN_DELTAS = 10.0 ** -np.arange(6.0, 16.0)
# The numpy certificate needs an extended np.longdouble (80-bit x87 on x86-64, quad on
# aarch64 Linux); where it is plain double (Windows, macOS arm64) it certifies nothing, and
# without numba every fit there falls back to cvxpy: a float64-only certificate was once
# fooled (decision 0071).
_EXTENDED = np.finfo(np.longdouble).nmant >= 63


@dataclass(frozen=True)
class BatchFit:
    """Optimal MBK models of ``S`` impedances on one grid, as arrays (struct of arrays).

    Attributes
    ----------
    M_kg, B_Ns_per_m, K_N_per_m : ndarray, shape (S,)
        The models' mass, damping and stiffness (>= 0).
    ade : ndarray, shape (S,)
        The achieved ADE of each model against its impedance.
    gap : ndarray, shape (S,)
        The certified duality gap: an upper bound on ``ade - (optimal ade)``.
    ade_lower_bound : ndarray, shape (S,)
        ``ade - gap`` clipped to ``[0, ade]``: no model has a lower ADE (weak duality).
    certified : ndarray of bool, shape (S,)
        ``gap <= GAP_RTOL ade + GAP_ATOL F`` (``F`` the zero model's ADE) and the fit is off
        the variable bound; an uncertified scene must be refitted (``fit_mbk_batch`` does).
    iterations : ndarray of int, shape (S,)
        Newton iterations spent on each scene.
    solve_time_s : float
        Wall time of the whole batch.
    weight, band, rule, n_points, terms
        The settings of the fits.

    """

    M_kg: np.ndarray
    B_Ns_per_m: np.ndarray
    K_N_per_m: np.ndarray
    ade: np.ndarray
    gap: np.ndarray
    ade_lower_bound: np.ndarray
    certified: np.ndarray
    iterations: np.ndarray
    solve_time_s: float
    weight: str
    band: tuple[float, float]
    rule: str
    n_points: int
    terms: str = "MBK"

    @property
    def params(self) -> np.ndarray:
        """``(S, 3)`` array of ``(M, B, K)`` in kg, N s/m, N/m."""
        return np.stack([self.M_kg, self.B_Ns_per_m, self.K_N_per_m], axis=1)


class _Data:
    """The scaled rows of S scenes on the grid's support (frequencies of positive weight)."""

    def __init__(self, Z: np.ndarray, w: np.ndarray, p: np.ndarray) -> None:
        keep = p > 0
        mag = np.abs(Z)
        psum = p.sum()
        self.scale = np.stack([(mag / w) @ p, mag @ p, (mag * w) @ p], axis=1) / psum
        w, Z, mag, p = w[keep], Z[:, keep], mag[:, keep], p[keep]
        s = self.scale
        rho = np.maximum(s[:, :1] * w + s[:, 2:] / w, s[:, 1:2])
        self.a_M = w * s[:, :1] / rho
        self.a_B = s[:, 1:2] / rho
        self.a_K = s[:, 2:] / (w * rho)
        self.y_re = Z.real / rho
        self.y_im = Z.imag / rho
        self.m = mag / rho
        self.c = p / self.m
        self.F = p.sum() * np.ones(Z.shape[0])  # ADE of the zero model (sum c_i m_i)
        self.pair_MK = np.stack([self.a_M**2, self.a_K**2, -self.a_M * self.a_K])
        self.pair_B = np.stack([self.a_B * self.a_M, -self.a_B * self.a_K])
        self.a_BB = self.a_B**2

    def take(self, idx: np.ndarray) -> _Data:
        out = object.__new__(_Data)
        for name, value in vars(self).items():
            if name.startswith("ext_"):  # extended-precision copies: rebuilt when needed
                continue
            out.__dict__[name] = value[:, idx] if name.startswith("pair") else value[idx]
        return out

    def residuals(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r_re = self.a_B * x[:, 1:2] - self.y_re
        r_im = self.a_M * x[:, :1] - self.a_K * x[:, 2:] - self.y_im
        return r_re, r_im

    def smoothed(self, x: np.ndarray, eps: np.ndarray) -> np.ndarray:
        r_re, r_im = self.residuals(x)
        r2 = r_re**2 + r_im**2
        return np.einsum("sn,sn->s", self.c, r2 / (np.sqrt(r2 + eps**2) + eps))

    def smoothed_rows(self, idx: np.ndarray, x: np.ndarray, eps: np.ndarray) -> np.ndarray:
        """:meth:`smoothed` of the scenes ``idx`` only (the line search's few failures)."""
        r_re = self.a_B[idx] * x[:, 1:2] - self.y_re[idx]
        r_im = self.a_M[idx] * x[:, :1] - self.a_K[idx] * x[:, 2:] - self.y_im[idx]
        r2 = r_re**2 + r_im**2
        return np.einsum("sn,sn->s", self.c[idx], r2 / (np.sqrt(r2 + eps**2) + eps))

    def exact(self, x: np.ndarray) -> np.ndarray:
        r_re, r_im = self.residuals(x)
        return np.einsum("sn,sn->s", self.c, np.hypot(r_re, r_im))


def _derivatives(data: _Data, x: np.ndarray, eps: np.ndarray):
    """Smoothed value, gradient, Hessian and the dual weights u at x."""
    r_re, r_im = data.residuals(x)
    r2 = r_re**2 + r_im**2
    e2 = eps**2
    s = np.sqrt(r2 + e2)
    value = np.einsum("sn,sn->s", data.c, r2 / (s + eps))
    k = data.c / s
    u_re, u_im = k * r_re, k * r_im
    g = np.stack([
        np.einsum("sn,sn->s", u_im, data.a_M),
        np.einsum("sn,sn->s", u_re, data.a_B),
        -np.einsum("sn,sn->s", u_im, data.a_K),
    ], axis=1)
    k3 = k / (s * s)
    m11 = k3 * (e2 + r_im**2)
    m22 = k3 * (e2 + r_re**2)
    m12 = -k3 * r_re * r_im
    mk = np.einsum("ksn,sn->sk", data.pair_MK, m22)  # MM, KK, MK
    bm = np.einsum("ksn,sn->sk", data.pair_B, m12)  # BM, BK
    bb = np.einsum("sn,sn->s", data.a_BB, m11)
    H = np.empty((x.shape[0], 3, 3))
    H[:, 0, 0], H[:, 2, 2], H[:, 1, 1] = mk[:, 0], mk[:, 1], bb
    H[:, 0, 2] = H[:, 2, 0] = mk[:, 2]
    H[:, 0, 1] = H[:, 1, 0] = bm[:, 0]
    H[:, 1, 2] = H[:, 2, 1] = bm[:, 1]
    return value, g, H, u_re, u_im, r_re, r_im


def _gap(data: _Data, x: np.ndarray, upper: np.ndarray, eps: np.ndarray) -> tuple[np.ndarray,
                                                                                   np.ndarray]:
    """Exact objective at x and the duality gap of x with a constructed feasible dual (>= 0).

    The dual point is the smoothed gradient's ``u_i = c_i r_i / sqrt(||r_i||^2 + eps_i^2)``
    (``||u_i|| < c_i``), corrected by ``du_i = k_i A_i h`` (``h`` from the 3x3 system
    ``(sum k_i A_i^T A_i) h = -g`` on the free terms) so that ``g = sum A_i^T u_i`` is 0 on
    every free term off its bound and >= 0 on one at 0 (the rounding-level gradient left by
    Newton then costs only a second-order change of the dual value), then scaled by
    ``theta <= 1`` back into the balls. ``k_i`` is ``c_i / m_i`` (all rows) or the room left
    in the ball over ``m_i`` (the rows at a kink); the smaller gap is kept. Its value is a
    lower bound on the optimum of the fit with or without the upper bound.
    """
    r_re, r_im = data.residuals(x)
    norm = np.hypot(r_re, r_im)
    f = np.einsum("sn,sn->s", data.c, norm)
    if not _EXTENDED:
        return f, np.full(f.shape, np.inf)
    re_e, im_e = _residuals_ext(data, x)
    f_ext = np.einsum("sn,sn->s", _ext_of(data, "c"), np.sqrt(re_e**2 + im_e**2))
    s = np.sqrt(norm**2 + eps**2)
    u_re, u_im = data.c * r_re / s, data.c * r_im / s
    free = np.broadcast_to(upper > 0, x.shape)
    slack = data.c * eps**2 / (s * (s + norm))  # c_i - ||u_i||, without cancellation
    both = np.eye(3)
    box = _optimum_box(data, f, upper)
    S = x.shape[0]
    best = np.full(S, np.inf)
    target = _TARGET_RTOL * f + 1e-16 * data.F

    def candidate(idx: np.ndarray, kind: str) -> np.ndarray:
        d = data if idx.size == S else data.take(idx)
        xs, fr = x[idx], free[idx]
        k = d.c / d.m if kind == "all" else slack[idx] / d.m
        G = _ATA(d, k)
        G = (np.where(fr[:, :, None] & fr[:, None, :], G, 0.0)
             + np.where(~fr, 1.0, 0.0)[:, :, None] * both)
        root = np.sqrt(np.maximum(np.diagonal(G, axis1=1, axis2=2), 1e-300))
        Gs = G / (root[:, :, None] * root[:, None, :])
        # The dual point is held in extended precision: in float64 its own rounding would
        # leave sum A_i^T v_i at ~1e-16 of sum |v_i| |A_i|, which the box multiplies (and a
        # float64 gradient's noise, through an ill-conditioned G, would throw v far out of
        # its balls).
        v_re, v_im = _ext(u_re[idx]), _ext(u_im[idx])
        ke = _ext(k)
        for _ in range(2):  # the correction, refined
            g_v = _AT_ext(d, v_re, v_im).astype(float)
            # Free terms off their bound get g = 0 (complementarity), at 0 g >= 0.
            need = np.where(fr, np.where(xs > 0, -g_v, np.maximum(-g_v, 0.0)), 0.0)
            h = np.linalg.solve(Gs, (need / root)[..., None])[..., 0] / root
            he = _ext(h)
            v_re = v_re + ke * (_ext_of(d, "a_B") * he[:, 1:2])
            v_im = v_im + ke * (_ext_of(d, "a_M") * he[:, :1] - _ext_of(d, "a_K") * he[:, 2:])
        # Into the balls, with room to spare for the rounding of the norm itself.
        over = (np.hypot(v_re, v_im) / _ext_of(d, "c")).max(axis=1)
        theta = (1 - _ext(1e-17)) / np.maximum(_ext(1.0), over)
        v_re, v_im = theta[:, None] * v_re, theta[:, None] * v_im
        # In extended precision: g_v sums terms up to ~1e8 times larger than itself (rows at
        # a near-zero of Z), so in float64 its rounding alone would swamp a 1e-13 gap.
        dual = _dual_value(d, xs, v_re, v_im, fr, box[idx], re_e[idx], im_e[idx])
        return np.where(np.isfinite(dual), f_ext[idx] - dual, np.inf)

    # Two ways to spread the correction, both valid duals (the smaller gap is kept): over all
    # rows (k = c / m), then, only for the scenes still above the target, over the rows with
    # room in their ball (k = slack / m: the rows at a kink, whose u is far from its bound
    # while every other row's is within ~eps^2 of it).
    todo = np.arange(S)
    for kind in ("all", "slack"):
        if todo.size == 0:
            break
        try:
            best[todo] = np.minimum(best[todo], candidate(todo, kind))
        except np.linalg.LinAlgError:
            continue
        todo = todo[best[todo] > target[todo]]
    return f, np.maximum(best, 0.0).astype(float)


def _ext(a: np.ndarray) -> np.ndarray:
    return np.asarray(a, dtype=np.longdouble)


def _ext_of(data: _Data, name: str) -> np.ndarray:
    """``data.<name>`` in extended precision, converted once per data set."""
    key = "ext_" + name
    if key not in data.__dict__:
        data.__dict__[key] = _ext(getattr(data, name))
    return data.__dict__[key]


def _residuals_ext(data: _Data, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    xe = _ext(x)
    r_re = _ext_of(data, "a_B") * xe[:, 1:2] - _ext_of(data, "y_re")
    r_im = (_ext_of(data, "a_M") * xe[:, :1] - _ext_of(data, "a_K") * xe[:, 2:]
            - _ext_of(data, "y_im"))
    return r_re, r_im


def _AT_ext(data: _Data, v_re: np.ndarray, v_im: np.ndarray) -> np.ndarray:
    """``sum_i A_i^T v_i`` in extended precision, shape (S, 3)."""
    ve_re, ve_im = _ext(v_re), _ext(v_im)
    # einsum sums longdouble without the products' temporaries (4x faster on 100 scenes).
    return np.stack([np.einsum("sn,sn->s", ve_im, _ext_of(data, "a_M")),
                     np.einsum("sn,sn->s", ve_re, _ext_of(data, "a_B")),
                     -np.einsum("sn,sn->s", ve_im, _ext_of(data, "a_K"))], axis=1)


def _dual_value(data: _Data, x: np.ndarray, v_re: np.ndarray, v_im: np.ndarray,
                free: np.ndarray, box: np.ndarray, r_re: np.ndarray,
                r_im: np.ndarray) -> np.ndarray:
    """``D(v) = min over the box of sum v_i.(A_i x' - y_i)`` in extended precision.

    ``-sum v.y + sum_j box_j min(0, g_j)`` with ``g = sum A_i^T v_i``, written as ``sum v.r -
    x.g + ...`` (the same number without cancellation against ``y``); fixed terms (bound 0,
    ``x_j = 0``) add nothing.
    """
    ve_re, ve_im = _ext(v_re), _ext(v_im)
    g = _AT_ext(data, v_re, v_im)
    value = (np.einsum("sn,sn->s", ve_re, r_re) + np.einsum("sn,sn->s", ve_im, r_im)
             - (_ext(x) * g).sum(axis=1)
             + np.where(free, _ext(box) * np.minimum(g, 0), 0).sum(axis=1))
    return value


def _optimum_box(data: _Data, f: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Upper bounds on every optimal x, from the objective ``f`` of a feasible point.

    An optimum has ``c_i ||r_i|| <= f`` on every row, so ``|a_B x_B - y_re| <= f / c_i`` bounds
    ``x_B``, and two rows (one where the spring dominates, one where the mass does) bound
    ``x_M`` and ``x_K``. The dual over this box is as valid as over ``[0, U]`` but multiplies a
    rounding-level negative gradient by a number of order one instead of ``U = 1e6``.
    """
    E_re = f[:, None] / data.c + np.abs(data.y_re)
    E_im = f[:, None] / data.c + np.abs(data.y_im)
    rows = np.arange(data.c.shape[0])
    ub_b = np.min(E_re / data.a_B, axis=1)
    i = np.argmin(E_im / data.a_K, axis=1)
    k = np.argmin(E_im / data.a_M, axis=1)
    aMi, aKi, aMk, aKk = (data.a_M[rows, i], data.a_K[rows, i], data.a_M[rows, k],
                          data.a_K[rows, k])
    Ei, Ek = E_im[rows, i], E_im[rows, k]
    det = np.abs(aMi * aKk - aKi * aMk)
    ok = (i != k) & (det > 0)
    ub_m = np.where(ok, (aKk * Ei + aKi * Ek) / np.where(ok, det, 1.0), np.inf)
    ub_k = np.where(ok, (aMk * Ei + aMi * Ek) / np.where(ok, det, 1.0), np.inf)
    return np.minimum(np.stack([ub_m, ub_b, ub_k], axis=1), upper)


def _AT(data: _Data, u_re: np.ndarray, u_im: np.ndarray) -> np.ndarray:
    """``sum_i A_i^T u_i`` for every scene, shape (S, 3)."""
    return np.stack([
        np.einsum("sn,sn->s", u_im, data.a_M),
        np.einsum("sn,sn->s", u_re, data.a_B),
        -np.einsum("sn,sn->s", u_im, data.a_K),
    ], axis=1)


def _ATA(data: _Data, k: np.ndarray) -> np.ndarray:
    """``sum_i k_i A_i^T A_i`` for every scene, shape (S, 3, 3)."""
    mk = np.einsum("ksn,sn->sk", data.pair_MK, k)
    G = np.zeros((k.shape[0], 3, 3))
    G[:, 0, 0], G[:, 2, 2] = mk[:, 0], mk[:, 1]
    G[:, 0, 2] = G[:, 2, 0] = mk[:, 2]
    G[:, 1, 1] = np.einsum("sn,sn->s", data.a_BB, k)
    return G


def _least_squares_start(data: _Data, upper: np.ndarray) -> np.ndarray:
    """Relative least squares (sum p e^2), projected on the box: the Newton start."""
    wgt = data.c / data.m
    S = data.c.shape[0]
    x = np.zeros((S, 3))
    if upper[1] > 0:
        x[:, 1] = (np.einsum("sn,sn->s", wgt * data.a_B, data.y_re)
                   / np.einsum("sn,sn->s", wgt, data.a_BB))
    free = [j for j in (0, 2) if upper[j] > 0]
    cols = {0: data.a_M, 2: -data.a_K}
    if free:
        G = np.array([[np.einsum("sn,sn->s", wgt * cols[i], cols[j]) for j in free]
                      for i in free]).transpose(2, 0, 1)
        b = np.array([np.einsum("sn,sn->s", wgt * cols[i], data.y_im) for i in free]).T
        G = G + 1e-14 * np.trace(G, axis1=1, axis2=2)[:, None, None] * np.eye(len(free))
        x[:, free] = np.linalg.solve(G, b[..., None])[..., 0]
    return np.clip(x, 0.0, upper)


def _newton(data: _Data, upper: np.ndarray, max_iter: int = _MAX_ITER):
    """Projected Newton with smoothing continuation on all scenes.

    Returns ``(x, iterations, smoothing, f, gap)``: per scene the best certified point seen
    (lowest ``f``) and its gap against the best lower bound seen (every stage's dual is a
    valid bound); NaN ``f`` for a scene never certified (the iteration limit).
    """
    S = data.c.shape[0]
    x = _least_squares_start(data, upper)
    delta = np.full(S, _DELTA0)
    iters = np.zeros(S, dtype=int)
    in_stage = np.zeros(S, dtype=int)
    last_gap = np.full(S, np.inf)
    best_f = np.full(S, np.inf)
    best_lower = np.full(S, -np.inf)
    best_x = x.copy()
    running = np.arange(S)
    fixed_terms = upper <= 0
    eye = np.eye(3)
    for _ in range(max_iter):
        if running.size == 0:
            break
        d = data if running.size == S else data.take(running)
        xr = x[running]
        eps = delta[running, None] * d.m
        value, g, H, *_ = _derivatives(d, xr, eps)
        up = upper[None, :]
        active = (fixed_terms[None, :] | ((xr <= 0) & (g > 0)) | ((xr >= up) & (g < 0)))
        Hm = np.where(active[:, :, None] | active[:, None, :], 0.0, H)
        Hm = Hm + np.where(active, 1.0, 0.0)[:, :, None] * eye
        # Jacobi-scaled solve: the scaled variables may still differ by many decades.
        root = np.sqrt(np.maximum(np.diagonal(Hm, axis1=1, axis2=2), 1e-300))
        Hs = Hm / (root[:, :, None] * root[:, None, :]) + 1e-14 * eye
        gm = np.where(active, 0.0, g)
        try:
            step = -np.linalg.solve(Hs, (gm / root)[..., None])[..., 0] / root
        except np.linalg.LinAlgError:
            step = -gm / root**2
        bad = ~np.all(np.isfinite(step), axis=1)
        step[bad] = 0.0
        # Projected Armijo backtracking, scene by scene (only the failing ones re-evaluated).
        t = np.ones(running.size)
        new = np.clip(xr + step, 0.0, up)
        slack = 1e-14 * (np.abs(value) + d.F * 1e-3)
        todo = np.arange(running.size)
        for _ls in range(40):
            if todo.size < running.size:
                fv = d.smoothed_rows(todo, new[todo], eps[todo])
            else:
                fv = d.smoothed(new, eps)
            decrease = np.einsum("sk,sk->s", g[todo], new[todo] - xr[todo])
            ok = fv <= value[todo] + 1e-4 * decrease + slack[todo]
            todo = todo[~ok]
            if todo.size == 0:
                break
            t[todo] *= 0.5
            new[todo] = np.clip(xr[todo] + t[todo, None] * step[todo], 0.0, up)
        else:
            new[todo] = xr[todo]  # no acceptable step: stay (the certificate decides)
        x[running] = new
        iters[running] += 1
        in_stage[running] += 1
        # A stage is done when the Newton decrement (affine invariant, unlike a step size on
        # variables that may differ by 1e12) says the smoothed objective is within a 1e-3
        # fraction of the smoothing of its minimum, or at rounding level, or the search stalls.
        dr = delta[running]
        decrement = -np.einsum("sk,sk->s", gm, step) / 2
        scale_f = np.abs(value) + 1e-6 * d.F
        done = decrement <= np.maximum(1e-3 * dr, 1e-15) * scale_f
        done |= np.isin(np.arange(running.size), todo) | (in_stage[running] >= _STAGE_ITER)
        finished = np.zeros(running.size, dtype=bool)
        early = done & (dr > _GAP_FROM)  # too smooth to certify yet: next stage directly
        if np.any(early):
            delta[running[early]] = dr[early] * _DELTA_FACTOR
            in_stage[running[early]] = 0
            done &= ~early
        if np.any(done):
            idx = np.flatnonzero(done)
            sub = d if idx.size == running.size else d.take(idx)
            f, gap = _gap(sub, new[idx], upper, eps[idx])
            at = running[idx]
            better = f < best_f[at]
            best_x[at[better]] = new[idx][better]
            best_f[at] = np.minimum(best_f[at], f)
            best_lower[at] = np.maximum(best_lower[at], f - gap)
            gap = best_f[at] - best_lower[at]
            f = best_f[at]
            target = _TARGET_RTOL * f + 1e-16 * sub.F
            last = dr[idx] <= _DELTA_MIN
            # Stop at the target, at the last smoothing, or once certified and no longer
            # improving (a rounding floor: smaller smoothing only makes Newton jitter).
            prev = last_gap[at]
            floor = (gap <= _STOP_RTOL * f + _STOP_ATOL * sub.F) & (gap > 0.1 * prev)
            finished[idx] = (gap <= target) | last | floor
            last_gap[at] = gap
            in_stage[at] = 0
            delta[at] = np.where(finished[idx], dr[idx],
                                 np.maximum(dr[idx] * _DELTA_FACTOR, _DELTA_MIN))
        running = running[~finished]
    never = ~np.isfinite(best_f)
    best_x[never] = x[never]
    best_f[never] = np.nan
    return best_x, iters, delta, best_f, np.maximum(best_f - best_lower, 0.0)


_PREPARED: dict[tuple, tuple] = {}  # the last grids prepared (their own copies; never written)
_PREPARED_MAX = 8


def _prepare(omega, weight, band, rule, terms):
    """The checked grid, band, quadrature-times-weight ``p`` and bounds of a fit.

    Memoized on the grid's bytes and the settings (a named weight): a single fit would
    otherwise spend ~60 us of its ~0.4 ms on the quadrature rule.
    """
    key = None
    arr = np.asarray(omega)
    if isinstance(weight, str) and isinstance(rule, str) and isinstance(terms, str) \
            and arr.dtype == np.float64 and arr.ndim == 1:
        key = (arr.tobytes(), weight, repr(band), rule, terms)
        hit = _PREPARED.get(key)
        if hit is not None:
            return hit
    out = _prepare_uncached(omega, weight, band, rule, terms)
    if key is not None:
        if len(_PREPARED) >= _PREPARED_MAX:
            _PREPARED.pop(next(iter(_PREPARED)))
        out = (out[0].copy(), *out[1:])
        _PREPARED[key] = out
    return out


def _prepare_uncached(omega, weight, band, rule, terms):
    if not terms or set(terms) - set("MBK") or len(set(terms)) != len(terms):
        raise CharacterizationError(
            f"terms = {terms!r}: give the model's terms as letters of 'MBK' (e.g. 'BK')"
        )
    w = _check_omega(omega)
    w1, w2 = (w[0], w[-1]) if band is None else _check_band(band)
    p = quadrature_weights(w, (w1, w2), rule) * weight_values(weight, w) / (w2 - w1)
    if not np.any(p > 0):
        raise CharacterizationError(
            f"weight {_weight_name(weight)!r} is zero on the whole band ({w1:.4g}, "
            f"{w2:.4g}) rad/s: nothing to fit (the log weight is zero below 1 rad/s)"
        )
    upper = np.array([_FREE if t in terms else 0.0 for t in "MBK"])
    return w, (float(w1), float(w2)), p, upper


def _check_batch(Z: np.ndarray, w: np.ndarray) -> np.ndarray:
    Z = np.asarray(Z, dtype=complex)
    if Z.ndim == 1:
        Z = Z[None, :]
    if Z.ndim != 2 or Z.shape[1] != w.size:
        raise CharacterizationError(
            f"Z has shape {Z.shape}; give (scenes, {w.size}) values, one row per scene on omega"
        )
    bad = ~np.isfinite(Z) | (Z == 0)
    if np.any(bad):
        s, i = np.argwhere(bad)[0]
        raise CharacterizationError(
            f"Z of scene {s} is non-finite or zero at {w[i]:.6g} rad/s ({int(bad.sum())} "
            "values); the relative distortion is undefined there (move the grid off poles and "
            "zeros of Z)"
        )
    return Z


def _consts() -> np.ndarray:
    """The iteration's constants, in the order :func:`._newton_kernel.solve` reads them."""
    return np.array([_DELTA0, _DELTA_MIN, _DELTA_FACTOR, _GAP_FROM, _MAX_ITER, _STAGE_ITER,
                     _STOP_RTOL, _STOP_ATOL, _TARGET_RTOL], dtype=float)


def _solve_compiled(Z: np.ndarray, w: np.ndarray, p: np.ndarray, upper: np.ndarray,
                    kernels: dict[str, Any]):
    """Every scene through the compiled fit (stages and double-double certificate).

    A scene it leaves uncertified is re-run by the numpy iteration (rounding differs; the
    smaller certified gap is kept) before :func:`fit_mbk_batch` hands it to cvxpy.
    """
    keep = p > 0
    if keep.all():
        Zk, wk, pk = np.ascontiguousarray(Z), np.ascontiguousarray(w), np.ascontiguousarray(p)
    else:
        Zk, wk, pk = np.ascontiguousarray(Z[:, keep]), w[keep], p[keep]
    S = Z.shape[0]
    x, scale = np.empty((S, 3)), np.empty((S, 3))
    f, gap, lower, delta, achieved = (np.empty(S) for _ in range(5))
    iters = np.empty(S, dtype=np.int64)
    psum = float(pk.sum())
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        kernels["solve"](Zk, wk, pk, psum, np.ascontiguousarray(upper, dtype=float), _consts(),
                         x, scale, f, gap, lower, iters, delta, achieved)
        F = np.full(S, psum)
        retry = np.flatnonzero(~(gap <= _STOP_RTOL * f + _STOP_ATOL * F))
        if retry.size:
            sub = _Data(Z[retry], w, p)
            x2, it2, d2, f2, gap2 = _newton(sub, upper)
            again = np.flatnonzero(np.isnan(f2))
            if again.size:
                part = sub.take(again)
                f2[again], gap2[again] = _gap(part, x2[again], upper, d2[again, None] * part.m)
            use = ~(gap2 >= gap[retry])
            pick = retry[use]
            x[pick], f[pick], gap[pick] = x2[use], f2[use], gap2[use]
            lower[pick] = f2[use] - gap2[use]
            achieved[pick] = _achieved(x[pick] * scale[pick], Z[pick], w, p)
            iters[retry] += it2
    return x, iters, f, gap, lower, scale, F, achieved


def _achieved(params: np.ndarray, Z: np.ndarray, w: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The ADE as :func:`hapfid.characterize.ade` defines it, from the unscaled parameters."""
    s = 1j * w
    model = params[:, :1] * s + params[:, 1:2] + params[:, 2:] / s
    return np.abs(model - Z) / np.abs(Z) @ p


def _kernels() -> dict[str, Any] | None:
    """The compiled functions of :mod:`._newton_kernel`, or None (no numba, or switched off)."""
    if not _USE_COMPILED:
        return None
    from ._newton_kernel import kernels

    return kernels()


def _gap_dd(data: _Data, x: np.ndarray, upper: np.ndarray, delta: np.ndarray,
            target_rtol: float = _TARGET_RTOL) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The compiled double-double certificate of :func:`_gap` (smoothing ``delta * m``).

    Returns the objective, the gap and the rigorous lower bound per scene; needs numba.
    """
    kernels = _kernels()
    if kernels is None:
        raise CharacterizationError("the double-double certificate needs numba (pip install "
                                    "hapfid[fast]) and fast._USE_COMPILED = True")
    S = data.c.shape[0]
    out = np.empty((S, 3))
    rows = [np.ascontiguousarray(a, dtype=float) for a in
            (data.a_M, data.a_B, data.a_K, data.y_re, data.y_im, data.c, data.m)]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        kernels["certify"](*rows, np.ascontiguousarray(data.F, dtype=float),
                           np.ascontiguousarray(x, dtype=float),
                           np.ascontiguousarray(upper, dtype=float),
                           np.ascontiguousarray(np.broadcast_to(delta, (S,)), dtype=float),
                           float(target_rtol), out)
    return out[:, 0], out[:, 1], out[:, 2]


def _solve_chunk(Z: np.ndarray, w: np.ndarray, p: np.ndarray, upper: np.ndarray):
    """The numpy iteration and extended-precision certificate on one chunk of scenes."""
    data = _Data(Z, w, p)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        x, iters, delta, f, gap = _newton(data, upper)
        again = np.flatnonzero(np.isnan(f))  # stopped by the iteration limit
        if again.size:
            sub = data.take(again)
            f[again], gap[again] = _gap(sub, x[again], upper, delta[again, None] * sub.m)
    return x, iters, f, gap, f - gap, data.scale, data.F, _achieved(x * data.scale, Z, w, p)


def _best_lower(data: _Data, x: np.ndarray, upper: np.ndarray, lower: np.ndarray,
                compiled: bool) -> np.ndarray:
    """The best lower bound on the optimum over the dual's smoothings at the final point.

    Every smoothing gives a feasible dual, so each value is a valid bound and the largest is
    kept. Both certificates that the platform has are scanned (the extended-precision one
    wherever ``np.longdouble`` is extended, the double-double one with numba), so the two
    paths judge a final point alike.
    """
    S = x.shape[0]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for delta in _SCAN_DELTAS:
            if compiled:
                lower = np.fmax(lower, _gap_dd(data, x, upper, np.full(S, delta))[2])
            if _EXTENDED:
                f_d, gap_d = _gap(data, x, upper, delta * data.m)
                lower = np.fmax(lower, f_d - gap_d)
    return lower


def solve_batch(
    Z: np.ndarray,
    omega: np.ndarray,
    weight: Weight = "linear",
    band: tuple[float, float] | None = None,
    rule: Rule = "trapezoid",
    *,
    terms: str = "MBK",
    gap_rtol: float = GAP_RTOL,
    gap_atol: float = GAP_ATOL,
) -> BatchFit:
    """Optimal MBK models of many impedances on one grid, each with its duality gap.

    No fallback: scenes with ``certified == False`` are returned as they are (use
    :func:`fit_mbk_batch` for fits that fall back to cvxpy).

    Parameters
    ----------
    Z : ndarray of complex, shape (S, n) or (n,)
        Impedances (N s/m), one row per scene, at ``omega``; finite and nonzero.
    omega : ndarray, shape (n,)
        Strictly increasing, positive frequencies in rad/s covering ``band``.
    weight : {"linear", "log", "per_decade"} or callable, optional
        The ADE weight W(w) (see :func:`~hapfid.characterize.weight_values`).
    band : (float, float), optional
        ``(w1, w2)`` in rad/s; default the whole grid.
    rule : {"trapezoid", "log_trapezoid"}, optional
        Integration rule (see :func:`~hapfid.characterize.quadrature_weights`).
    terms : str, optional
        Terms of the model, letters of ``"MBK"`` (missing terms are held at 0).
    gap_rtol, gap_atol : float, optional
        Certificate: ``gap <= gap_rtol * ade + gap_atol * F`` (``F`` the zero model's ADE).

    Returns
    -------
    BatchFit

    """
    w, band_, p, upper = _prepare(omega, weight, band, rule, terms)
    Z = _check_batch(Z, w)
    start = time.perf_counter()
    kernels = _kernels()
    if kernels is not None:
        x, iters, f, gap, lower, scale, F, achieved = _solve_compiled(Z, w, p, upper, kernels)
    else:
        parts = [_solve_chunk(Z[i:i + _CHUNK], w, p, upper) for i in range(0, len(Z), _CHUNK)]
        x, iters, f, gap, lower, scale, F, achieved = (np.concatenate(a)
                                                       for a in zip(*parts, strict=True))
    weak = np.flatnonzero(np.isfinite(f) & ~(gap <= gap_rtol * f + gap_atol * F))
    if weak.size:
        lower[weak] = _best_lower(_Data(Z[weak], w, p), x[weak], upper, lower[weak],
                                  kernels is not None)
        gap[weak] = np.maximum(f[weak] - lower[weak], 0.0)
    params = x * scale
    finite = np.all(np.isfinite(params), axis=1) & np.isfinite(gap)
    on_bound = np.any(x >= 0.999 * _FREE, axis=1)
    certified = finite & ~on_bound & (gap <= gap_rtol * f + gap_atol * F)
    lower = np.clip(lower, 0.0, achieved)
    return BatchFit(
        M_kg=params[:, 0], B_Ns_per_m=params[:, 1], K_N_per_m=params[:, 2], ade=achieved,
        gap=gap, ade_lower_bound=lower, certified=certified, iterations=iters,
        solve_time_s=time.perf_counter() - start, weight=_weight_name(weight), band=band_,
        rule=rule, n_points=w.size, terms=terms,
    )


def fit_mbk_batch(
    Z: np.ndarray,
    omega: np.ndarray,
    weight: Weight = "linear",
    band: tuple[float, float] | None = None,
    rule: Rule = "trapezoid",
    *,
    terms: str = "MBK",
    solvers: Sequence[str] | None = None,
    tol: float | None = None,
) -> list:
    """Optimal MBK models of many impedances: certified Newton fits, cvxpy where not certified.

    Parameters
    ----------
    Z : ndarray of complex, shape (S, n)
        Impedances (N s/m), one row per scene, at ``omega``.
    omega : ndarray, shape (n,)
        Strictly increasing, positive frequencies in rad/s covering ``band``.
    weight : {"linear", "log", "per_decade"} or callable, optional
        The ADE weight W(w).
    band : (float, float), optional
        ``(w1, w2)`` in rad/s; default the whole grid.
    rule : {"trapezoid", "log_trapezoid"}, optional
        Integration rule.
    terms : str, optional
        Terms of the model, letters of ``"MBK"``.
    solvers : sequence of str, optional
        cvxpy solvers of the fallback (default :data:`~hapfid.characterize.DEFAULT_SOLVERS`).
    tol : float, optional
        Tolerance of the fallback (default :data:`~hapfid.characterize.DEFAULT_TOL`).

    Returns
    -------
    list of MBKFit
        One per scene. A certified fit has ``solver == "hapfid-newton"``, ``ade -
        ade_lower_bound`` its certified gap and one attempt, ``("hapfid-newton@gap<=1e-10",
        "certified")``; a scene that was not certified carries the cvxpy fit, with the
        Newton attempt and its gap first in ``attempts`` (a normal outcome, not warned; the
        cvxpy solvers' own fallbacks warn :class:`~hapfid.exceptions.SolverFallbackWarning`).

    """
    from .mbk import DEFAULT_SOLVERS, DEFAULT_TOL, MBKFit, MBKProblem

    batch = solve_batch(Z, omega, weight, band, rule, terms=terms)
    Z = _check_batch(Z, np.asarray(omega, dtype=float))
    per_scene = batch.solve_time_s / max(len(batch.ade), 1)
    label = f"{SOLVER_NAME}@gap<={GAP_RTOL:.0e}"
    fits = []
    for s in range(len(batch.ade)):
        if batch.certified[s]:
            fits.append(MBKFit(
                M_kg=float(batch.M_kg[s]), B_Ns_per_m=float(batch.B_Ns_per_m[s]),
                K_N_per_m=float(batch.K_N_per_m[s]), ade=float(batch.ade[s]),
                solver=SOLVER_NAME, status="optimal", solve_time_s=per_scene,
                weight=batch.weight, band=batch.band, rule=rule, n_points=batch.n_points,
                terms=terms, tol=GAP_RTOL, attempts=((label, "certified"),),
                ade_lower_bound=float(batch.ade_lower_bound[s]), polish="solver",
            ))
            continue
        # A normal, documented outcome (decision 0144): cvxpy is the reference the Newton
        # fit is held to, so its result is as good; the handoff is recorded in attempts.
        reason = f"uncertified (gap {batch.gap[s]:.2e}, ade {batch.ade[s]:.3e})"
        ref = MBKProblem(batch.n_points).solve(
            Z[s], omega, weight, band, rule, terms=terms,
            solvers=DEFAULT_SOLVERS if solvers is None else solvers,
            tol=DEFAULT_TOL if tol is None else tol)
        fits.append(_replace(ref, attempts=((label, reason), *ref.attempts),
                             solve_time_s=ref.solve_time_s + per_scene))
    return fits


def _replace(fit, **changes):
    from dataclasses import replace

    return replace(fit, **changes)
