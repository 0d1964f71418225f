"""How well the data determine an optimal MBK model: each parameter's range within tolerance.

The ADE is convex in ``(M, B, K)``, but it can be nearly flat in one of them: a parameter whose
term contributes little to the impedance on the band (a spring above its corner frequency, a
mass below it) can move a long way while the ADE moves by less than the fit's own tolerance.
The point the solver returns is then one of many equally good answers, and printing it to ten
digits says more than the data do (issue 30: the Fig. 6 damper-spring refit's K = 8.521 N/m
moves the ADE by 2e-5 over K = 0-15 N/m).

:func:`parameter_ranges` gives, for every free parameter, the interval of its values whose
best model (the other parameters refitted, all >= 0) has an ADE within ``tol`` of the fit's:
the profile of the ADE over that parameter, cut at ``fit.ade + tol``. The profile is convex, so
the set is an interval; each end is found by stepping out from the point until the profile
exceeds the cut and then Brent's method. A profile value is the existing fit
(:func:`~hapfid.characterize.fit_mbk`) of the remaining terms to ``Z - (held term)``, with the
weight multiplied by ``|Z - held| / |Z|`` so that its objective is exactly the ADE against
``Z``.

The default ``tol`` is what the fit's ADE is known to: the larger of the slack under which the
fit's certificate calls a fit optimal (``1e-7`` of the zero model's ADE,
``hapfid.characterize.mbk._check_certificate``) and the ADE's own quadrature error (the
Richardson estimate of :func:`~hapfid.characterize.ade`, ``return_error=True``). Models whose
ADEs differ by less are not told apart by the fit: a finer grid could rank them the other way
(the damper-spring refit of Fig. 6 moves from K = 8.5 to 29 N/m between a 2000-point grid with
the band edges and a 400-point one). Decision record 0160.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from .distortion import ade
from .quadrature import Rule, Weight, weight_values

if TYPE_CHECKING:
    from .mbk import MBKFit

__all__ = ["RANGE_TOL", "default_tol", "parameter_ranges", "with_ranges"]

#: Default ADE tolerance of a range, as a fraction of the zero model's ADE: the certificate's
#: slack (mbk._check_certificate, max(1e3 tol, 1e-7) at the default tol 1e-10).
RANGE_TOL = 1e-7
_TERMS = "MBK"


def parameter_ranges(
    fit: MBKFit,
    Z: np.ndarray,
    omega: np.ndarray,
    weight: Weight,
    rule: Rule = "trapezoid",
    *,
    tol: float | None = None,
    method: str = "auto",
) -> tuple[tuple[float, float], ...]:
    """Each parameter's values whose best model has an ADE within ``tol`` of ``fit.ade``.

    Parameters
    ----------
    fit : MBKFit
        The fit of ``Z`` on ``omega`` (its band and terms are used).
    Z : ndarray of complex
        The impedance that was fitted, at ``omega`` (N s/m).
    omega : ndarray
        The fit's grid in rad/s.
    weight : {"linear", "log", "per_decade"} or callable
        The fit's weight (a callable must be the one the fit used).
    rule : {"trapezoid", "log_trapezoid"}
        The fit's integration rule.
    tol : float, optional
        ADE tolerance (absolute, in ADE units); default :func:`default_tol`.
    method : {"auto", "newton", "cvxpy"}
        Solver of the profile's refits (:func:`~hapfid.characterize.fit_mbk`).

    Returns
    -------
    tuple of (float, float)
        ``(low, high)`` for M (kg), B (N s/m) and K (N/m), in that order; ``(0, 0)`` for a
        term the model does not have, ``high = inf`` where no value up to ``1e6`` times the
        parameter's natural scale leaves the tolerance.
    """
    Z = np.asarray(Z, dtype=complex)
    w = np.asarray(omega, dtype=float)
    band = tuple(fit.band)
    cut = fit.ade + (default_tol(fit, Z, w, weight, rule) if tol is None else float(tol))
    inside = (w >= band[0]) & (w <= band[1])
    mag = np.abs(Z[inside])
    scales = {"M": float(np.mean(mag / w[inside])), "B": float(np.mean(mag)),
              "K": float(np.mean(mag * w[inside]))}
    out = []
    for j, term in enumerate(_TERMS):
        if term not in fit.terms:
            out.append((0.0, 0.0))
            continue
        profile = _profile(fit, Z, w, weight, rule, j, method)
        point = fit.params[j]
        scale = max(abs(point), 1e-9 * scales[term])
        low = 0.0 if profile(0.0) <= cut else _end(profile, cut, point, 0.0, scale)
        high = _end(profile, cut, point, 1e6 * max(scales[term], abs(point)), scale)
        out.append((low, high))
    return tuple(out)


def with_ranges(
    fit: MBKFit, Z: np.ndarray, omega: np.ndarray, weight: Weight, rule: Rule = "trapezoid",
    *, tol: float | None = None, method: str = "auto",
) -> MBKFit:
    """``fit`` with its :func:`parameter_ranges` (``MBKFit.ranges``, ``MBKFit.range_tol``).

    Parameters
    ----------
    fit, Z, omega, weight, rule, tol, method
        As :func:`parameter_ranges`.

    Returns
    -------
    MBKFit
    """
    Z = np.asarray(Z, dtype=complex)
    used = default_tol(fit, Z, omega, weight, rule) if tol is None else float(tol)
    ranges = parameter_ranges(fit, Z, omega, weight, rule, tol=used, method=method)
    return replace(fit, ranges=ranges, range_tol=used)


def default_tol(fit: MBKFit, Z: np.ndarray, omega: np.ndarray, weight: Weight,
                rule: Rule = "trapezoid") -> float:
    """What the fit's ADE is known to: certificate slack or quadrature error, the larger.

    Parameters
    ----------
    fit, Z, omega, weight, rule
        As :func:`parameter_ranges`.

    Returns
    -------
    float
        ``max(RANGE_TOL * ADE of the zero model, Richardson estimate of the fit's ADE's
        quadrature error)``, in ADE units (the error estimate counts as 0 where the grid
        cannot give one).
    """
    Z = np.asarray(Z, dtype=complex)
    w = np.asarray(omega, dtype=float)
    band = tuple(fit.band)
    zero = ade(np.zeros_like(Z), Z, w, weight, band, rule)
    _, error = ade(fit.impedance(w), Z, w, weight, band, rule, return_error=True)
    return max(RANGE_TOL * zero, error if np.isfinite(error) else 0.0)


def _profile(fit: MBKFit, Z: np.ndarray, w: np.ndarray, weight: Weight, rule: Rule, j: int,
             method: str) -> Callable[[float], float]:
    """The ADE's profile over parameter ``j``: the best ADE with that parameter held."""
    from ..exceptions import HapfidWarning
    from .mbk import fit_mbk, mbk_impedance

    rest = "".join(t for t in fit.terms if t != _TERMS[j])
    base = weight_values(weight, w)
    cache: dict[float, float] = {}

    def value(v: float) -> float:
        if v in cache:
            return cache[v]
        held = [0.0, 0.0, 0.0]
        held[j] = float(v)
        Z_held = mbk_impedance(*held, w)
        if not rest:
            out = ade(Z_held, Z, w, weight, fit.band, rule)
        else:
            shifted = Z - Z_held
            ratio = np.abs(shifted) / np.abs(Z)
            if not np.all(ratio > 0):  # the held term cancels Z at a grid point
                out = math.inf
            else:
                with warnings.catch_warnings():
                    # a refitted term at its bound 0, a fallback to cvxpy: normal here
                    warnings.simplefilter("ignore", HapfidWarning)
                    part = fit_mbk(shifted, w, lambda _: base * ratio, fit.band, rule,
                                   terms=rest, method=method)
                out = ade(Z_held + part.impedance(w), Z, w, weight, fit.band, rule)
        cache[v] = out
        return out

    return value


def _end(profile: Callable[[float], float], cut: float, point: float, limit: float,
         scale: float) -> float:
    """Where the convex ``profile`` crosses ``cut`` between ``point`` and ``limit``."""
    from scipy.optimize import brentq

    sign = 1.0 if limit > point else -1.0
    inner, step = point, scale * 1e-6
    while True:
        outer = point + sign * step
        if (outer - limit) * sign >= 0:
            outer = limit
        if profile(outer) > cut:
            break
        if outer == limit:
            return limit if limit == 0.0 else math.inf
        inner, step = outer, step * 4.0
    return float(brentq(lambda v: profile(v) - cut, min(inner, outer), max(inner, outer),
                        xtol=1e-12 * max(abs(inner), abs(outer), scale), rtol=1e-12))
