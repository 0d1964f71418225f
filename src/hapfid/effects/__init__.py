"""Effects of a haptic display, one component each, and the registry scenes draw from.

A scene names its effects; only those are built. ``REGISTRY`` maps a scene's effect name to
its class; :func:`register` adds one (the simulator registers its simulation-only effects).
"""

from __future__ import annotations

from .base import Effect, EffectError
from .delay import Delay
from .sampling import Sampling
from .velocity_filter import VelocityFilter

__all__ = ["REGISTRY", "Delay", "Effect", "EffectError", "Sampling", "VelocityFilter", "register"]

REGISTRY: dict[str, type[Effect]] = {}


def register(cls: type[Effect]) -> type[Effect]:
    """Register an effect class under its ``name`` (usable as a class decorator)."""
    if not cls.name:
        raise ValueError(f"{cls.__name__} has no name")
    REGISTRY[cls.name] = cls
    return cls


for _cls in (Sampling, VelocityFilter, Delay):
    register(_cls)
