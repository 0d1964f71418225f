"""Closed-loop impedance theory: continuous and hybrid models, effective impedances, bandwidths."""

from ._common import PoleWarning
from .closed_forms import (
    damper_low_frequency_mass,
    damping_bandwidth,
    high_frequency_damping,
    low_frequency_damping,
    stability_margin,
    stiffness_bandwidth,
)
from .effective import ORDERS, EffectiveImpedances, effective_impedances, unwrap_phase
from .impedance import closed_loop_impedance, impedance_function
from .passivity import energy_generating_bands, is_passive

__all__ = [
    "ORDERS",
    "EffectiveImpedances",
    "PoleWarning",
    "closed_loop_impedance",
    "damper_low_frequency_mass",
    "damping_bandwidth",
    "effective_impedances",
    "energy_generating_bands",
    "high_frequency_damping",
    "impedance_function",
    "is_passive",
    "low_frequency_damping",
    "stability_margin",
    "stiffness_bandwidth",
    "unwrap_phase",
]
