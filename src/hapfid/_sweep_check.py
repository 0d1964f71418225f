"""Where the local polynomial estimate of a sweep fails its model (decision 0134).

The local polynomial method (:mod:`hapfid._sweep`) assumes that ``G`` and the record's
transient are polynomials across its window of ``2 R + 1`` bins. Near a lightly damped
resonance they are not: the response's half-power width ``2 zeta w_n`` can be a few bins,
the transient rings at the same poles, and the fit is biased -- noise-free, by 4 % at a
closed-loop damping ratio of 0.1 and by a third at 0.03 on a 60 s chirp -- while the degree
test of :mod:`hapfid._sweep` sees no significant change. Two checks, each against an
estimate whose own error is known:

Narrower windows (a Lepski rule)
    The same local model over half the window, a quarter, ... (``NARROW_SHARE``, down to
    ``MIN_HALF_BINS`` and while the force and the transient stay apart,
    ``MAX_INFLATION``). An approximation bias shrinks with the window, noise grows; where
    two windows are both unbiased they differ by noise whose variance is at most the
    narrower one's (a Hausman test: the wider is the more efficient). The estimate kept is
    that of the widest window that agrees with every narrower one within that noise (plus
    the narrower one's own significant degree change), at a family-wise false-alarm rate
    of ``FALSE_ALARM`` over the windows compared. Where no window at most ``NARROW_SHARE``
    of the kept one's confirms it, the change from its wider neighbour, the bias it can
    detect, goes into its band (``approx``). A capture whose model holds keeps its window;
    near a sharp resonance a narrower one is taken.
The segment-averaged estimate
    Welch's H1 on the same capture, with its stated noise, its taper-lag bound (decision
    0130) and its resolution bias. Where the local estimate lies outside that band widened
    by its own, the model has failed at a scale even the narrowest window cannot see (it
    spans the resonance); where its own stated error (noise and detected bias) exceeds the
    segment-averaged one's, it has nothing to add. In both cases the local estimate is not
    used and the segment-averaged one stays (``rejected``), as where the force does not
    excite the whole window.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._sweep import MAX_INFLATION, MIN_HALF_BINS, window_estimate

__all__ = ["CHI2_95", "FALSE_ALARM", "NARROW_SHARE", "check_local_polynomial"]

#: Each narrower window's half-width as a share of the previous one's.
NARROW_SHARE = 0.5
#: Chance that a window whose model holds is narrowed all the same (its noise alone).
FALSE_ALARM = 0.01
#: 95 % quantile of |e| / sigma for a circular complex error whose Re and Im each have
#: standard deviation sigma: sqrt(-2 ln 0.05) (chi-square with 2 degrees of freedom).
CHI2_95 = float(np.sqrt(-2.0 * np.log(0.05)))
_KEYS = ("G", "rel", "dof", "degree", "approx", "coherence", "inflation")


def check_local_polynomial(
    sweep: dict[str, Any], F: np.ndarray, M: np.ndarray, dw: float, omega: np.ndarray,
    welch: dict[str, np.ndarray],
) -> dict[str, Any]:
    """Narrow the window where the local model is biased; reject it where Welch does better.

    Parameters
    ----------
    sweep : dict
        :func:`hapfid._sweep.local_polynomial`'s output (updated in place and returned).
    F, M : ndarray
        The whole record's DFTs it was computed from.
    dw : float
        Bin spacing in rad/s.
    omega : ndarray
        Its frequencies in rad/s.
    welch : dict
        The segment-averaged estimate on ``omega``: ``G``; ``rel`` (standard error of each of
        Re and Im over ``|G|``); ``lag`` (the taper-lag bound over ``|G|``, as it enters the
        band); ``resolution`` (the resolution-bias estimate over ``|G|``).

    Returns
    -------
    dict
        ``sweep`` with, where a narrower window was taken, that window's estimate and
        ``half_bins``; ``valid`` cleared where it disagrees with the segment-averaged estimate
        beyond both bands or states more error than it; and per frequency ``rejected`` (so
        cleared).
    """
    for i in np.flatnonzero(sweep["valid"]):
        fits = _nested_windows(F, M, omega[i] / dw, int(sweep["half_bins"][i]),
                               {k: sweep[k][i] for k in _KEYS})
        chosen = _widest_agreeing(fits)
        sweep["half_bins"][i] = chosen["half"]
        for key in _KEYS:
            sweep[key][i] = chosen[key]
    with np.errstate(invalid="ignore", divide="ignore"):
        welch_band = CHI2_95 * welch["rel"] + welch["lag"] + welch["resolution"]
        gap = np.abs(sweep["G"] - welch["G"]) / np.abs(welch["G"])
        allowed = CHI2_95 * np.hypot(welch["rel"], sweep["rel"]) + welch["lag"] + \
            welch["resolution"] + sweep["approx"]
        worse = ~(CHI2_95 * sweep["rel"] + sweep["approx"] <= welch_band)
    sweep["rejected"] = sweep["valid"] & (~(gap <= allowed) | worse)
    sweep["valid"] = sweep["valid"] & ~sweep["rejected"]
    return sweep


def _nested_windows(F: np.ndarray, M: np.ndarray, at: float, half: int,
                    first: dict) -> list[dict]:
    """The estimate over ``half`` and over each narrower usable window, widest first."""
    fits = [{**first, "half": half}]
    while (small := max(int(NARROW_SHARE * half), MIN_HALF_BINS)) < half:
        fit = window_estimate(F, M, at, small)
        if fit is None or not fit["inflation"] <= MAX_INFLATION:
            break
        fits.append({**fit, "half": small})
        half = small
    return fits


def _widest_agreeing(fits: list[dict]) -> dict:
    """The widest window's fit that agrees with every narrower one within its noise.

    Where a wider window disagreed and no window at most ``NARROW_SHARE`` of the chosen
    one's width confirms it, its ``approx`` holds the wider neighbour's change: the bias
    it can detect.
    """
    def agrees(k: int) -> bool:
        # |e| / sigma of a circular complex error exceeds c with probability exp(-c^2 / 2):
        # c for FALSE_ALARM over the narrower windows compared (Bonferroni)
        others = fits[k + 1:]
        c = np.sqrt(-2.0 * np.log(FALSE_ALARM / max(len(others), 1)))
        return all(abs(fits[k]["G"] - b["G"]) <= abs(b["G"]) * (c * b["rel"] + b["approx"])
                   for b in others)

    k = next(k for k in range(len(fits)) if agrees(k))
    chosen = dict(fits[k])
    confirmed = any(b["half"] <= NARROW_SHARE * chosen["half"] + 0.5 for b in fits[k + 1:])
    if k > 0 and not confirmed:
        change = abs(fits[k - 1]["G"] - chosen["G"]) / abs(chosen["G"])
        chosen["approx"] = max(chosen["approx"], change)
    return chosen
