"""The fast path: a linear scene's closed loop as rational filters run by ``lfilter``.

With the device ``G = Gn/Gd`` (held force -> sampled position), the sensor stage
``S = Sn/Sd`` plus additive disturbances ``d``, and the loop law ``L = A C`` (actuator stage
times the control law ``C = F (K + B V)`` of the feedback stage ``F`` and velocity stage
``V``), the loop ``x = G (f + u)``, ``x_m = S x + d``, ``u = -L x_m`` gives

    x = (Gn Ld Sd f - Gn Ln Sd d) / (Gd Ld Sd + Gn Ln Sn),

then ``x_m`` and ``u`` by two more filters. Every polynomial is in powers of ``z^-1``
and sparse (a delay of ``k`` samples is ``k`` zeros), so no root is ever computed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..effects import Effect
from .plant import Plant

__all__ = ["LoopPolynomials", "loop_polynomials", "run_linear"]


def _add(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    out = np.zeros(max(p.size, q.size), dtype=np.result_type(p, q))
    out[: p.size] += p
    out[: q.size] += q
    return out


def _product(effects: Sequence[Effect], T: float, mp: Any = None
             ) -> tuple[np.ndarray, np.ndarray]:
    num, den = np.ones(1), np.ones(1)
    for e in effects:
        n, d = e.coefficients(T) if mp is None else e.coefficients_mp(T, mp)
        num, den = np.convolve(num, n), np.convolve(den, d)
    return num, den


def loop_polynomials(gn: np.ndarray, gd: np.ndarray, stages: dict[str, list[Effect]],
                     K: float, B: float, T: float, mp: Any = None) -> dict[str, np.ndarray]:
    """The loop's polynomials (in powers of ``z^-1``) from the device and the stages.

    ``sn, sd`` (sensor), ``ln, ld`` (the loop law ``L``) and ``den = Gd Ld Sd + Gn Ln Sn``, not
    normalized. With ``mp`` (an mpmath context) the effects give
    :meth:`~hapfid.effects.Effect.coefficients_mp` and every array holds mpf at its precision
    (the stability verdict near the unit circle); without it, floats.

    Parameters
    ----------
    gn, gd : ndarray
        The device, held force -> sampled position.
    stages : dict of str to list of Effect
        The scene's effects grouped by stage (:func:`hapfid.effects.by_stage`).
    K, B : float
        Virtual stiffness (N/m) and damping (N s/m).
    T : float
        Sample period in s.
    mp : mpmath context, optional
        Extended precision.

    Returns
    -------
    dict of str to ndarray

    """
    sn, sd = _product(stages["sensor"], T, mp)
    vn, vd = _product(stages["velocity"], T, mp)
    fn, fd = _product(stages["feedback"], T, mp)
    an, ad = _product(stages["actuator"], T, mp)
    ln = np.convolve(np.convolve(an, fn), _add(K * vd, B * vn))
    ld = np.convolve(np.convolve(ad, fd), vd)
    den = _add(
        np.convolve(np.convolve(gd, ld), sd),
        np.convolve(np.convolve(gn, ln), sn),
    )
    return {"sn": sn, "sd": sd, "ln": ln, "ld": ld, "den": den}


class LoopPolynomials:
    """The loop's transfer functions, assembled from the scene's effects by stage.

    Attributes ``num_f``, ``num_d`` and ``den`` give ``x`` from ``f`` and ``d``; ``sn/sd`` the
    sensor stage; ``ln/ld`` the loop law ``L``.

    Parameters
    ----------
    plant : Plant
        The discretized device.
    K : float
        Virtual stiffness in N/m.
    B : float
        Virtual damping in N s/m.
    stages : dict of str to list of Effect
        The scene's effects grouped by stage (:func:`hapfid.effects.by_stage`).

    """

    def __init__(self, plant: Plant, K: float, B: float, stages: dict[str, list[Effect]]):
        T = plant.sample_period_s
        self.gn, self.gd = plant.transfer()
        parts = loop_polynomials(self.gn, self.gd, stages, K, B, T)
        self.sn, self.sd = parts["sn"], parts["sd"]
        self.ln, self.ld = parts["ln"], parts["ld"]
        den = parts["den"]
        self.den = den / den[0]
        self.num_f = np.convolve(np.convolve(self.gn, self.ld), self.sd) / den[0]
        self.num_d = -np.convolve(np.convolve(self.gn, self.ln), self.sd) / den[0]


def run_linear(
    poly: LoopPolynomials, force: np.ndarray, disturbance: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """Measured position and rendered force for the exogenous ``force`` (from rest).

    Parameters
    ----------
    poly : LoopPolynomials
        The loop's transfer functions.
    force : ndarray
        Exogenous force in N, one value per sample.
    disturbance : ndarray or None
        Sensor-stage disturbance (position noise) in m per sample, or None.

    """
    from scipy import signal  # 0.55 s to import: only when run (decision 0141)

    x = signal.lfilter(poly.num_f, poly.den, force)
    if disturbance is not None:
        x = x + signal.lfilter(poly.num_d, poly.den, disturbance)
    xm = signal.lfilter(poly.sn, poly.sd, x)
    if disturbance is not None:
        xm = xm + disturbance
    u = -signal.lfilter(poly.ln, poly.ld, xm)
    return xm, u
