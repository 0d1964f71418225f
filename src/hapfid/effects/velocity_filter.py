"""First-order low-pass filter on the velocity estimate."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .base import Effect, EffectError, Kernel, SimContext, Stage

__all__ = ["VelocityFilter"]


@dataclass(frozen=True)
class VelocityFilter(Effect):
    """Unity-DC-gain first-order low-pass ``w0 / (s + w0)`` on the velocity estimate.

    Exactly one of ``cutoff_rad_s`` and ``cutoff_hz`` is given in the scene; the effect keeps
    the cut-off in rad/s. The hybrid model uses the discrete filter of eq. 23,
    ``H(z) = (1 - a) z / (z - a)`` with ``a = exp(-w0 T)``.

    Parameters
    ----------
    cutoff_rad_s : float
        Cut-off w0 in rad/s (> 0); scenes may give ``cutoff_hz`` instead.

    """

    name: ClassVar[str] = "velocity_filter"
    stage: ClassVar[Stage] = "velocity"
    params_schema: ClassVar[dict[str, Any]] = {
        "type": "object",
        "additionalProperties": False,
        "properties": {
            "cutoff_rad_s": {"type": "number", "description": "Cut-off w0 in rad/s."},
            "cutoff_hz": {"type": "number", "description": "Cut-off in Hz (w0 = 2 pi f)."},
        },
    }

    cutoff_rad_s: float

    @classmethod
    def from_params(cls, params: dict[str, Any], sample_period_s: float) -> VelocityFilter:
        """Build from ``cutoff_rad_s`` or ``cutoff_hz`` (exactly one, > 0)."""
        given = [k for k in ("cutoff_rad_s", "cutoff_hz") if params.get(k) is not None]
        if len(given) != 1:
            raise EffectError(
                "effects.velocity_filter: give exactly one of cutoff_rad_s or cutoff_hz "
                f"(got {given or 'neither'})"
            )
        value = float(params[given[0]])
        if not value > 0 or not math.isfinite(value):
            raise EffectError(
                f"effects.velocity_filter.{given[0]} = {value}: the cut-off must be a finite "
                "number > 0 (remove the velocity_filter effect for no filtering)"
            )
        return cls(cutoff_rad_s=value if given[0] == "cutoff_rad_s" else 2 * math.pi * value)

    @property
    def cutoff_hz(self) -> float:
        """Cut-off frequency in Hz."""
        return self.cutoff_rad_s / (2 * math.pi)

    def velocity_factor(self, s: np.ndarray) -> np.ndarray:
        """Continuous low-pass ``w0 / (s + w0)``."""
        return self.cutoff_rad_s / (s + self.cutoff_rad_s)

    def velocity_factor_z(self, z: np.ndarray, sample_period_s: float) -> np.ndarray:
        """Discrete low-pass of eq. 23, written in ``1/z`` to stay finite for large ``|z|``."""
        a = math.exp(-self.cutoff_rad_s * sample_period_s)
        return (1.0 - a) / (1.0 - a / z)

    def coefficients(self, sample_period_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Eq. 23 in powers of ``z^-1``: ``(1 - a) / (1 - a z^-1)``."""
        a = math.exp(-self.cutoff_rad_s * sample_period_s)
        return np.array([1.0 - a]), np.array([1.0, -a])

    def coefficients_mp(self, sample_period_s: float, mp: Any) -> tuple[np.ndarray, np.ndarray]:
        """Eq. 23 at ``mp``'s precision (``1 - a`` as ``-expm1(-w0 T)``: no cancellation)."""
        x = mp.mpf(self.cutoff_rad_s) * mp.mpf(sample_period_s)
        one_minus_a = -mp.expm1(-x)
        return (np.array([one_minus_a], dtype=object),
                np.array([mp.mpf(1), one_minus_a - 1], dtype=object))

    def stepper(self, ctx: SimContext) -> Callable[[float], float]:
        """``y_k = a y_{k-1} + (1 - a) u_k``, starting from rest."""
        a = math.exp(-self.cutoff_rad_s * ctx.sample_period_s)
        state = [0.0]

        def step(u: float) -> float:
            state[0] = a * state[0] + (1.0 - a) * u
            return state[0]

        return step

    def kernel(self, ctx: SimContext) -> Kernel:
        """The same recursion (``params = [a]``, ``state = [y]``)."""
        a = math.exp(-self.cutoff_rad_s * ctx.sample_period_s)
        return Kernel(_low_pass, np.array([a]), np.zeros(1))

    def blocks(self, model: str, sample_period_s: float) -> list[tuple[str, str]]:
        """The low-pass filter on the velocity estimate, continuous or eq. 23."""
        tf = "$\\omega_0/(s+\\omega_0)$" if model == "continuous" else "$H(z)$ (eq. 23)"
        return [("velocity", f"low-pass {tf}\n$\\omega_0$ = {self.cutoff_rad_s:.4g} rad/s")]


def _low_pass(u: float, k: int, p: np.ndarray, s: np.ndarray) -> float:
    a = p[0]
    s[0] = a * s[0] + (1.0 - a) * u
    return s[0]
