"""The local polynomial estimate of a swept force's capture (docs/decisions/0134).

A sweep (chirp) puts the force's power at each frequency into a short stretch of the record,
so a Hann segment holding that stretch sees the response lag behind the taper: the
segment-averaged H1 carries a lag bias that is the same in every run (decision 0130), up to
100-200 times its noise. The whole record's DFT has no taper. For a linear time-invariant
display, ``M_k = G(w_k) F_k + T_k + V_k`` exactly, where ``T_k`` is the transient of the
record's start and end (a smooth function of frequency) and ``V_k`` the noise. The
local polynomial method (Pintelon and Schoukens, *System Identification*, 2nd ed., sec. 7.2)
fits, around each frequency, ``G`` and ``T`` as polynomials in the bin offset over ``2 R + 1``
bins by least squares; the noise variance comes from the residuals. ``R`` grows with frequency
(``RELATIVE_HALF_WIDTH`` of ``w``, at least ``MIN_HALF_BINS`` bins), so a window spans the
same relative band everywhere.

The degree is chosen by the data: it starts at ``DEGREE`` and is raised, up to
``MAX_DEGREE``, while one more degree changes ``G`` by more than twice that change's own noise
(at a sweep's high signal-to-noise ratio the local model's approximation error can exceed the
noise) and the window still has twice as many bins as parameters. A significant change the
window cannot afford goes into the band, which is otherwise the residual noise, t-scaled by
its degrees of freedom. A window is only estimated where the force excites all of it: the force's
power in every bin of the window is at least ``FLATNESS`` of the window's largest (not at the
sweep's ends, nor across a fast sweep's ripples). And it is only used where ``G F`` and the
transient can be told apart: where the force's phase turns slowly across the window (a fast
sweep at low frequency, a few bins from the record's start) the two are nearly collinear and
the variance of ``G`` is inflated far above ``s^2 / sum |F|^2`` (``MAX_INFLATION``). Where
the local polynomial estimate is not used, the caller keeps its segment-averaged one.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

__all__ = ["DEGREE", "FLATNESS", "MAX_DEGREE", "MAX_INFLATION", "MIN_HALF_BINS",
           "RELATIVE_HALF_WIDTH", "half_width", "local_polynomial", "window_estimate"]

#: Degree of the local polynomials of G and of the transient to start from (decision 0134).
DEGREE = 4
#: Highest degree the data may raise it to: while one more degree changes G by more than
#: twice that change's noise, the higher degree is taken (if the window has at least twice as
#: many bins as parameters); a significant change beyond goes into the band.
MAX_DEGREE = 6
#: Half-width of the window, in bins, at least.
MIN_HALF_BINS = 10
#: Half-width of the window as a fraction of the frequency (where that exceeds MIN_HALF_BINS;
#: decision 0134 measured 0.10-0.25).
RELATIVE_HALF_WIDTH = 0.2
#: A window is estimated where its smallest force power is at least this of its largest.
FLATNESS = 0.2
#: The estimate is used where its variance is at most this multiple of ``s^2 / sum |F|^2``
#: over the window (measured: 3.5-4 where the force's phase varies fast across the window,
#: 1e3-1e15 where it does not and G F and the transient cannot be told apart).
MAX_INFLATION = 10.0


def local_polynomial(
    F: np.ndarray, M: np.ndarray, dw: float, omega: np.ndarray, where: np.ndarray
) -> dict[str, Any]:
    """Local polynomial estimate of ``G = M / F`` at the frequencies ``omega[where]``.

    Parameters
    ----------
    F, M : ndarray
        The whole record's one-sided DFTs of the force (hold-aligned as the estimate asks)
        and of the motion, on the bins ``k dw``.
    dw : float
        Bin spacing in rad/s.
    omega : ndarray
        Frequencies in rad/s, below Nyquist.
    where : ndarray of bool
        The frequencies to estimate (the others are left invalid).

    Returns
    -------
    dict
        Per frequency: ``G``, ``rel`` (standard error of each of Re and Im over ``|G|``),
        ``dof`` (real degrees of freedom of ``rel``), ``degree`` (of the local polynomials),
        ``approx`` (the significant change of a degree the window cannot afford, over ``|G|``;
        0 where there is none), ``half_bins`` (the window's half-width), ``coherence`` (the share of
        the window's output power that is not noise), ``inflation`` (the variance of ``G``
        over ``s^2 / sum |F|^2``) and ``valid`` (the force excites the whole window and
        ``inflation`` is at most ``MAX_INFLATION``).
    """
    size = omega.size
    out = {
        "G": np.full(size, np.nan, dtype=complex), "rel": np.full(size, np.nan),
        "dof": np.zeros(size), "degree": np.zeros(size, int), "approx": np.zeros(size),
        "coherence": np.zeros(size),
        "valid": np.zeros(size, bool), "inflation": np.full(size, np.nan),
        "half_bins": np.zeros(size, int),
    }
    for i in np.flatnonzero(where):
        out["half_bins"][i] = half_width(omega[i], dw)
        best = window_estimate(F, M, omega[i] / dw, out["half_bins"][i])
        if best is None:
            continue
        for key in ("G", "rel", "dof", "degree", "approx", "coherence", "inflation"):
            out[key][i] = best[key]
        out["valid"][i] = best["inflation"] <= MAX_INFLATION
    return out


def half_width(omega: float, dw: float) -> int:
    """The window's half-width in bins at ``omega`` rad/s for bins ``dw`` apart."""
    return max(MIN_HALF_BINS, int(RELATIVE_HALF_WIDTH * omega / dw))


def window_estimate(F: np.ndarray, M: np.ndarray, at: float, half: int) -> dict | None:
    """The local polynomial estimate at bin position ``at`` over ``2 half + 1`` bins, or None."""
    k = int(round(at))
    if k - half < 1 or k + half >= F.size:
        return None
    window = slice(k - half, k + half + 1)
    Fw, Mw = F[window], M[window]
    power = np.abs(Fw) ** 2
    if power.min() < FLATNESS * power.max():
        return None
    offset = (at - k) / half  # where the frequency sits between bins, in r / R
    fit = _fit(Fw, Mw, half, DEGREE, offset)
    approx = 0.0
    for degree in range(DEGREE + 1, MAX_DEGREE + 2):
        if 2 * (degree + 1) >= 2 * half + 1:  # no residual left to test with
            break
        up = _fit(Fw, Mw, half, degree, offset)
        change = abs(up.g - fit.g)
        # the higher degree's extra variance is the noise of the change (nested fits)
        if change <= 2.0 * np.sqrt(max(up.var - fit.var, 0.0)):
            break  # the data do not ask for a higher degree
        if degree > MAX_DEGREE or 4 * (degree + 1) > 2 * half + 1:
            approx = change  # asked for but not affordable here: the change goes into the band
            break
        fit = up
    if not (np.isfinite(fit.g) and abs(fit.g) > 0 and fit.var >= 0):
        return None
    return {
        "G": fit.g, "rel": np.sqrt(fit.var / 2.0) / abs(fit.g), "dof": 2.0 * fit.dof,
        "degree": fit.degree,
        "approx": approx / abs(fit.g),
        "coherence": max(0.0, 1.0 - fit.s2 * (2 * half + 1) / max(
            float(np.sum(np.abs(Mw) ** 2)), np.finfo(float).tiny)),
        "inflation": fit.var / fit.s2 * float(np.sum(power)),
    }


class _Fit(NamedTuple):
    degree: int
    g: complex  # G at the frequency
    var: float  # its variance (of the complex value)
    s2: float  # residual variance per bin
    dof: int  # complex degrees of freedom of s2


def _fit(F: np.ndarray, M: np.ndarray, half: int, degree: int, offset: float) -> _Fit:
    """Least squares ``M = P_g(r) F + P_t(r)`` over the window, both of degree ``degree``."""
    r = np.arange(-half, half + 1) / half
    powers = np.vander(r, degree + 1, increasing=True)
    A = np.hstack([powers * F[:, None], powers])
    Q, R = np.linalg.qr(A)
    coef = np.linalg.solve(R, Q.conj().T @ M)
    dof = r.size - A.shape[1]
    s2 = float(np.sum(np.abs(M - A @ coef) ** 2)) / dof
    e = np.concatenate([offset ** np.arange(degree + 1), np.zeros(degree + 1)])
    u = np.linalg.solve(R.conj().T, e)
    return _Fit(degree, complex(e @ coef), s2 * float(np.vdot(u, u).real), s2, dof)
