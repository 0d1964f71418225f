"""Shared fixtures: scenes built in code, the repository root."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import settings

import hapfid

ROOT = Path(__file__).resolve().parents[1]

# CI runs a fixed set of examples (no flaky red from a fresh random draw); local runs explore.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


def make_scene(
    *,
    env: str = "spring_damper",
    K: float = 50.0,
    B: float = 1.0,
    m: float = 0.1,
    b: float = 0.1,
    T: float = 0.001,
    cutoff_rad_s: float | None = 125.0,
    delay_s: float | None = 0.0,
    sampling: bool = True,
    name: str = "test_scene",
) -> hapfid.Scene:
    """Build a scene in code with the paper's defaults (only the named effects)."""
    environment = {"type": env}
    if env in ("spring", "spring_damper"):
        environment["stiffness_N_per_m"] = K
    if env in ("damper", "spring_damper"):
        environment["damping_Ns_per_m"] = B
    effects = {}
    if sampling:
        effects["sampling"] = {}
    if cutoff_rad_s is not None:
        effects["velocity_filter"] = {"cutoff_rad_s": cutoff_rad_s}
    if delay_s is not None:
        effects["delay"] = {"delay_s": delay_s}
    return hapfid.Scene.from_dict(
        {
            "name": name,
            "device": {"mass_kg": m, "damping_Ns_per_m": b},
            "environment": environment,
            "render": {"sample_period_s": T},
            "effects": effects,
        }
    )


@pytest.fixture
def root() -> Path:
    return ROOT
