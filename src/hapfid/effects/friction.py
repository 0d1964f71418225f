"""Coulomb friction in the device, integrated exactly between samples."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

from .._phi import phi1, phi2
from .base import Effect, SimContext, Stage, number_param_schema

__all__ = ["CoulombFriction"]


@dataclass(frozen=True)
class CoulombFriction(Effect):
    """Dry friction of magnitude ``coulomb_N`` opposing the device's motion (stick-slip).

    Between samples the applied force is held (zero-order hold), so the motion is piecewise
    exact: while moving in direction ``s`` the device is a mass-damper under the constant
    force ``F - s F_c``; if the velocity reaches zero inside the sample the device sticks
    when ``|F| <= F_c`` and otherwise slips in the direction of ``F`` for the rest of it.
    No sub-stepping, no smoothing of ``sign(v)``. Nonlinear: sample-by-sample path only.
    """

    name: ClassVar[str] = "friction"
    linear: ClassVar[bool] = False
    impedance_role: ClassVar[str] = "excluded"
    stage: ClassVar[Stage] = "plant"
    params_schema: ClassVar[dict[str, Any]] = number_param_schema(
        "coulomb_N", "Coulomb (dry) friction force magnitude in N."
    )

    coulomb_N: float

    def stepper(self, ctx: SimContext) -> Callable[[float, float, float], tuple[float, float]]:
        """``(x, v, F) -> (x, v)`` one sample later, with ``F`` held."""
        m, b, fc, T = ctx.mass_kg, ctx.damping_Ns_per_m, self.coulomb_N, ctx.sample_period_s
        a = b / m

        def slide(x: float, v: float, fe: float, h: float) -> tuple[float, float]:
            y = -a * h
            return (
                x + v * h * phi1(y) + fe / m * h * h * phi2(y),
                v * math.exp(y) + fe / m * h * phi1(y),
            )

        def advance(x: float, v: float, force: float) -> tuple[float, float]:
            h = T
            if v == 0.0:
                if abs(force) <= fc:
                    return x, 0.0
                v_dir = math.copysign(1.0, force)
            else:
                v_dir = math.copysign(1.0, v)
            fe = force - v_dir * fc
            x1, v1 = slide(x, v, fe, h)
            if v1 * v_dir >= 0.0:
                return x1, v1
            # The velocity reaches zero at t_stop < h: stop there, then stick or slip.
            t_stop = -m * v / fe if b == 0 else math.log1p(-b * v / fe) / a
            x, _ = slide(x, v, fe, t_stop)
            h -= t_stop
            if abs(force) <= fc:
                return x, 0.0
            return slide(x, 0.0, force - math.copysign(fc, force), h)

        return advance

    def blocks(self, model: str, sample_period_s: float) -> list[tuple[str, str]]:
        """Coulomb friction inside the device."""
        return [("plant", f"Coulomb friction\n{self.coulomb_N:.3g} N")]
