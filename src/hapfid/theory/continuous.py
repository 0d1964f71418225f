"""The entirely continuous closed-loop model of the paper (section 2, eq. 1-7).

The impedance is evaluated in factored form,

    Z(jw) = m jw + b + F(jw) * (K / (jw) + B * H(jw)),

where ``F`` is the product of the scene's feedback-path factors (half-sample delay of the
sampling effect, the exact external delay ``exp(-jw t_d)``) and ``H`` the product of its
velocity-path factors (the first-order low-pass). This is eq. 1 with ``G_d = 1/(m s^2 + b s)``
and expands to eq. 3, 5 and 6 for the spring, damper and spring-damper; no polynomial is ever
formed, so there is no conditioning loss at high order and no Pade approximation of the delay.
"""

from __future__ import annotations

import numpy as np

from ..scene import Scene
from ._common import as_omega, warn_excluded_effects, warn_if_at_pole

__all__ = ["continuous_impedance"]


def continuous_impedance(scene: Scene, omega: np.ndarray | float) -> np.ndarray:
    """Closed-loop impedance F_h / V of the continuous model at ``s = j omega``.

    Parameters
    ----------
    scene : Scene
        The display; only the effects it names are modelled.
    omega : array_like
        Angular frequencies in rad/s, any shape; negative values give the conjugate.

    Returns
    -------
    ndarray of complex
        Z(j omega) in N s/m, the shape of ``omega``. At ``omega = 0`` a spring gives ``inf``
        (with a :class:`~hapfid.theory.PoleWarning`).

    """
    w = as_omega(omega)
    warn_excluded_effects(scene)
    warn_if_at_pole(scene, w)
    s = 1j * w
    T = scene.sample_period_s
    feedback: np.ndarray | float = 1.0
    velocity: np.ndarray | float = 1.0
    for effect in scene.effects:
        if effect.impedance_role == "factor":
            feedback = feedback * effect.feedback_factor(s, T)
            velocity = velocity * effect.velocity_factor(s)
    if not (scene.K and np.any(w == 0)):
        spring = scene.K / s if scene.K else 0.0
        return scene.m * s + scene.b + feedback * (spring + scene.B * velocity)
    # At the spring's pole s = 0 the value is inf (warned above); elsewhere as usual.
    at_pole = w == 0
    with np.errstate(divide="ignore", invalid="ignore"):
        spring = scene.K / np.where(at_pole, 1.0, s)
        z = scene.m * s + scene.b + feedback * (spring + scene.B * velocity)
    return np.where(at_pole, complex(np.inf, 0.0), z)
