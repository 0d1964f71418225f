"""The device between samples: a mass-damper discretized exactly under a zero-order hold."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

__all__ = ["Plant", "zoh_step", "zoh_transfer_mp"]


@dataclass(frozen=True)
class Plant:
    """``m x'' + b x' = F`` with ``F`` held over each sample of length ``T``.

    ``ad`` and ``bd`` are the exact discretization of the state ``(x, v)``, from the matrix
    exponential of the augmented system (independent of the closed form the hybrid theory
    uses, so the simulator-versus-theory test checks both).

    Attributes
    ----------
    mass_kg : float
        Device mass m in kg.
    damping_Ns_per_m : float
        Device damping b in N s/m.
    sample_period_s : float
        Sample period T in s.
    ad : ndarray
        2 x 2 state transition of ``(x, v)`` over one sample.
    bd : ndarray
        Input vector of the held force over one sample.

    """

    mass_kg: float
    damping_Ns_per_m: float
    sample_period_s: float
    ad: np.ndarray
    bd: np.ndarray

    @classmethod
    def from_device(cls, mass_kg: float, damping_Ns_per_m: float, sample_period_s: float) -> Plant:
        """Discretize the device ``(m, b)`` at sample period ``T``.

        Parameters
        ----------
        mass_kg : float
            Device mass m in kg (> 0).
        damping_Ns_per_m : float
            Device damping b in N s/m (>= 0).
        sample_period_s : float
            Sample period T in s (> 0).

        """
        aug = np.zeros((3, 3))
        aug[0, 1] = 1.0
        aug[1, 1] = -damping_Ns_per_m / mass_kg
        aug[1, 2] = 1.0 / mass_kg
        phi = expm(aug * sample_period_s)
        return cls(mass_kg, damping_Ns_per_m, sample_period_s, phi[:2, :2], phi[:2, 2])

    def stepper(self) -> Callable[[float, float, float], tuple[float, float]]:
        """``(x, v, force) -> (x, v)`` one sample later with ``force`` held (plain floats)."""
        (a00, a01), (a10, a11) = self.ad.tolist()
        b0, b1 = self.bd.tolist()

        def advance(x: float, v: float, force: float) -> tuple[float, float]:
            return a00 * x + a01 * v + b0 * force, a10 * x + a11 * v + b1 * force

        return advance

    def kernel_params(self) -> np.ndarray:
        """``[a00, a01, a10, a11, b0, b1]``, the parameters of :func:`zoh_step`."""
        return np.concatenate([self.ad.ravel(), self.bd])

    def transfer(self) -> tuple[np.ndarray, np.ndarray]:
        """Held force -> sampled position, ``(num, den)`` in powers of ``z^-1``."""
        a, bd = self.ad, self.bd
        num = np.array([0.0, bd[0], a[0, 1] * bd[1] - a[1, 1] * bd[0]])
        den = np.array([1.0, -(a[0, 0] + a[1, 1]), a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]])
        return num, den


def _phi(x, order: int, mp):
    """``phi_order(-x) = sum_k (-x)^k / (k + order)!`` at ``mp``'s precision (x >= 0)."""
    if x > 1:  # closed forms: no harmful cancellation for x > 1
        e = mp.exp(-x)
        return (1 - e) / x if order == 1 else (e - 1 + x) / (x * x)
    term = mp.mpf(1) / mp.factorial(order)
    total, k = term, 0
    eps = mp.mpf(2) ** (-mp.prec - 8)
    while abs(term) > eps * abs(total):
        k += 1
        term = term * (-x) / (k + order)
        total += term
    return total


def zoh_transfer_mp(mass_kg: float, damping_Ns_per_m: float, sample_period_s: float,
                    mp) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`Plant.transfer` in closed form at ``mp``'s precision (object arrays of mpf).

    With ``x = b T / m``, ``p = exp(-x)`` and ``phi_1, phi_2`` the exponential's divided
    differences at ``-x`` (series below ``x = 1``, so ``1 - p`` and the held position keep
    their relative accuracy as ``T -> 0``): ``den = 1 - (1 + p) z^-1 + p z^-2`` and
    ``num = (T^2 / m) (phi_2 z^-1 + (phi_1^2 - p phi_2) z^-2)``; ``b = 0`` gives the double
    integrator ``(T^2 / 2m) (z^-1 + z^-2)``. The stability verdict near the unit circle uses it
    (decision 0150); a test holds it to :meth:`Plant.from_device`'s matrix exponential.

    Parameters
    ----------
    mass_kg, damping_Ns_per_m, sample_period_s : float
        The device and the sample period, as for :meth:`Plant.from_device`.
    mp : mpmath context
        The context (``mpmath.mp``) at the working precision.

    Returns
    -------
    (ndarray, ndarray)
        ``(num, den)`` in powers of ``z^-1``.

    """
    m, b, T = mp.mpf(mass_kg), mp.mpf(damping_Ns_per_m), mp.mpf(sample_period_s)
    x = b * T / m
    phi1, phi2 = _phi(x, 1, mp), _phi(x, 2, mp)
    p = 1 - x * phi1
    scale = T * T / m
    num = np.array([mp.mpf(0), scale * phi2, scale * (phi1 * phi1 - p * phi2)], dtype=object)
    den = np.array([mp.mpf(1), -(1 + p), p], dtype=object)
    return num, den


def zoh_step(x: float, v: float, force: float, p: np.ndarray, s: np.ndarray) -> tuple:
    """:meth:`Plant.stepper`'s ``advance`` as a compiled-path plant step.

    Parameters
    ----------
    x, v : float
        Position (m) and velocity (m/s) at the start of the sample.
    force : float
        Force held over the sample (N).
    p : ndarray
        :meth:`Plant.kernel_params`.
    s : ndarray
        Unused (the device state is ``x, v``).

    Returns
    -------
    tuple of float
        ``(x, v)`` one sample later.

    """
    return p[0] * x + p[1] * v + p[4] * force, p[2] * x + p[3] * v + p[5] * force
