"""The phi functions of exact exponential discretization, stable near zero.

``phi1(y) = (e^y - 1) / y`` and ``phi2(y) = (e^y - 1 - y) / y^2`` give the zero-order-hold
discretization of a mass-damper (``y = -b T / m``) without the cancellation of the textbook
formulas as ``b -> 0`` or ``T -> 0``. Shared by the hybrid theory model and the friction
effect's exact between-sample steps.
"""

from __future__ import annotations

import math

__all__ = ["phi1", "phi2"]


def phi1(y: float) -> float:
    """(e^y - 1) / y, exact at y = 0."""
    return math.expm1(y) / y if y != 0 else 1.0


def phi2(y: float) -> float:
    """(e^y - 1 - y) / y^2, with a series where cancellation would cost digits."""
    if abs(y) < 1e-4:
        return 0.5 + y / 6.0 + y * y / 24.0 + y**3 / 120.0
    return (math.expm1(y) - y) / (y * y)
