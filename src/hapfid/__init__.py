"""hapfid: how accurately a haptic display renders what it was asked to render.

Reproduces Colonnese, Siu, Abbott and Okamura, "Rendered and Characterized Closed-Loop
Accuracy of Impedance-Type Haptic Displays" (IEEE ToH 2015) as a library and a workflow.
"""

from importlib.metadata import PackageNotFoundError, version

from .characterize import CharacterizationError, MBKFit, ade, fit_mbk
from .estimate import EstimationError, FrequencyResponse, estimate_impedance
from .logs import Capture, CaptureError, read_capture, write_capture
from .scene import Scene, SceneError, StabilityWarning, load_scene
from .simulation import simulate
from .sysid import IdentificationError, MBKEstimate, identify_mbk
from .theory import (
    EffectiveImpedances,
    PoleWarning,
    closed_loop_impedance,
    effective_impedances,
    unwrap_phase,
)

try:
    __version__ = version("hapfid")
except PackageNotFoundError:  # running from a source tree without installing
    __version__ = "0.0.0+unknown"

__all__ = [
    "Capture",
    "CaptureError",
    "CharacterizationError",
    "EffectiveImpedances",
    "EstimationError",
    "FrequencyResponse",
    "IdentificationError",
    "MBKEstimate",
    "MBKFit",
    "PoleWarning",
    "Scene",
    "SceneError",
    "StabilityWarning",
    "__version__",
    "ade",
    "closed_loop_impedance",
    "effective_impedances",
    "estimate_impedance",
    "fit_mbk",
    "identify_mbk",
    "load_scene",
    "read_capture",
    "simulate",
    "unwrap_phase",
    "write_capture",
]
