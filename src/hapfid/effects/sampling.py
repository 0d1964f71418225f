"""Sampling: A/D of position and D/A of force through a zero-order hold."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .base import Effect, Kernel, SimContext, Stage

__all__ = ["Sampling"]


@dataclass(frozen=True)
class Sampling(Effect):
    """Position sampled every T and force held between samples (zero-order hold).

    In the continuous model (paper section 2) the A/D-D/A pair is represented by a delay of
    half a sample, ``exp(-s T / 2)``. In the hybrid model it is structural: the device is
    replaced by its zero-order-hold equivalent and the velocity by the backward difference
    ``D(z) = (z - 1) / (T z)`` (eq. 22); see :mod:`hapfid.theory.hybrid`.
    """

    name: ClassVar[str] = "sampling"
    stage: ClassVar[Stage] = "velocity"

    def feedback_factor(self, s: np.ndarray, sample_period_s: float) -> np.ndarray:
        """Half-sample delay ``exp(-s T / 2)`` of the sample-and-hold pair."""
        return np.exp(-s * (sample_period_s / 2.0))

    def velocity_factor_z(self, z: np.ndarray, sample_period_s: float) -> np.ndarray:
        """Backward difference ``(z - 1) / (T z)`` replacing the derivative (eq. 22)."""
        return (1.0 - 1.0 / z) / sample_period_s

    def coefficients(self, sample_period_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Backward difference ``(1 - z^-1) / T`` on the sampled position."""
        return np.array([1.0, -1.0]) / sample_period_s, np.ones(1)

    def coefficients_mp(self, sample_period_s: float, mp: Any) -> tuple[np.ndarray, np.ndarray]:
        """The backward difference with ``1 / T`` at ``mp``'s precision."""
        inv = 1 / mp.mpf(sample_period_s)
        return np.array([inv, -inv], dtype=object), np.array([mp.mpf(1)], dtype=object)

    def stepper(self, ctx: SimContext) -> Callable[[float], float]:
        """Backward difference of successive samples; the display starts at rest."""
        T = ctx.sample_period_s
        last = [0.0]

        def step(x: float) -> float:
            v = (x - last[0]) / T
            last[0] = x
            return v

        return step

    def kernel(self, ctx: SimContext) -> Kernel:
        """The same backward difference (``params = [T]``, ``state = [last sample]``)."""
        return Kernel(_backward_difference, np.array([ctx.sample_period_s]), np.zeros(1))

    def blocks(self, model: str, sample_period_s: float) -> list[tuple[str, str]]:
        """Continuous: one half-sample delay; hybrid: sampler, backward difference, ZOH."""
        T_ms = f"{sample_period_s * 1e3:g} ms"
        if model == "continuous":
            return [("feedback", f"A/D + D/A\n$e^{{-sT/2}}$, T = {T_ms}")]
        return [("sensor", f"sampler\nT = {T_ms}"), ("velocity", "$D(z) = (z-1)/(Tz)$"),
                ("actuator", "zero-order\nhold")]


def _backward_difference(x: float, k: int, p: np.ndarray, s: np.ndarray) -> float:
    v = (x - s[0]) / p[0]
    s[0] = x
    return v
