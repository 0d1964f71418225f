"""The effect component: one class per physical effect of a haptic display.

Every effect knows its part in each view of the display, so that theory, simulator and
diagram are assembled from the same list and cannot disagree about what a scene contains:

* ``feedback_factor`` / ``velocity_factor``: its factor in the continuous closed-loop
  impedance (paper eq. 1-7), on the whole virtual-environment path or only on the velocity
  estimate;
* ``feedback_factor_z`` / ``velocity_factor_z``: the same in the hybrid (sampled) model of the
  Appendix, evaluated at ``z = exp(j omega T)``;
* ``impedance_role``: whether it enters the linear impedance at all (``"factor"``), is
  additive and leaves the impedance unchanged (``"none"``, e.g. sensor noise), or is
  nonlinear and cannot be represented by a linear impedance (``"excluded"``).

Simulation steps and diagram blocks are added by the simulator and diagram modules through
the same classes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np

__all__ = ["Effect", "EffectError"]

ImpedanceRole = Literal["factor", "none", "excluded"]


class EffectError(ValueError):
    """An effect's parameters are missing or invalid; the message names the field and fix."""


@dataclass(frozen=True)
class Effect:
    """Base class of all effects; subclasses are frozen dataclasses of their parameters."""

    name: ClassVar[str] = ""
    linear: ClassVar[bool] = True
    impedance_role: ClassVar[ImpedanceRole] = "factor"
    #: JSON schema of the effect's parameter mapping (validated at the door).
    params_schema: ClassVar[dict[str, Any]] = {
        "type": "object",
        "additionalProperties": False,
        "properties": {},
    }

    @classmethod
    def from_params(cls, params: dict[str, Any], sample_period_s: float) -> Effect:
        """Build the effect from its validated scene parameters.

        Parameters
        ----------
        params : dict
            The effect's mapping from the scene (already schema-validated).
        sample_period_s : float
            The render loop's sample period T, for effects whose meaning depends on it.
        """
        return cls(**params)

    def params(self) -> dict[str, Any]:
        """Return the effect's parameters as a plain mapping (the inverse of from_params)."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}

    # --- continuous model (paper eq. 1-7) ------------------------------------------------
    def feedback_factor(self, s: np.ndarray, sample_period_s: float) -> np.ndarray | float:
        """Factor on the whole virtual-environment feedback path at Laplace variable ``s``."""
        return 1.0

    def velocity_factor(self, s: np.ndarray) -> np.ndarray | float:
        """Factor on the velocity estimate only (the damper path)."""
        return 1.0

    # --- hybrid model (paper Appendix, eq. 22-24) ----------------------------------------
    def feedback_factor_z(self, z: np.ndarray, sample_period_s: float) -> np.ndarray | float:
        """Factor on the discrete feedback path at ``z = exp(j omega T)``."""
        return 1.0

    def velocity_factor_z(self, z: np.ndarray, sample_period_s: float) -> np.ndarray | float:
        """Factor on the discrete velocity estimate (after the backward difference)."""
        return 1.0
