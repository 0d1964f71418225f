"""The workflow's ``characterize`` settings mapping, applied to the library's characterization."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..characterize import DEFAULT_TOL, MBKFit, Weight, characterize_scene
from ..scene import Scene

__all__ = ["characterize_with"]


def characterize_with(
    scene: Scene, band: tuple[float, float], weight: Weight, settings: Mapping[str, Any],
    *, ranges: bool = False,
) -> MBKFit:
    """Characterize a scene with the workflow's ``characterize`` settings mapping.

    Parameters
    ----------
    scene : Scene
        The display.
    band : (float, float)
        Characterization band in rad/s.
    weight : {"linear", "log", "per_decade"} or callable
        The weighting function.
    settings : mapping
        ``n_points`` and optional ``spacing``, ``rule``, ``model``, ``tol`` (config section
        ``characterize``) and ``method`` (default ``"auto"``: the certified Newton fit, cvxpy
        where its certificate fails; decision 0073).
    ranges : bool
        Also each parameter's range within the fit's tolerance (``MBKFit.ranges``).
    """
    return characterize_scene(
        scene, band, settings["n_points"], weight, model=settings.get("model", "continuous"),
        spacing=settings.get("spacing", "log"), rule=settings.get("rule", "trapezoid"),
        tol=settings.get("tol", DEFAULT_TOL), method=settings.get("method", "auto"),
        ranges=ranges,
    )


