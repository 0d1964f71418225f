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
from .control_systems import DiscreteLoop, discrete_loop, impedance_frd
from .effective import ORDERS, EffectiveImpedances, effective_impedances, unwrap_phase
from .impedance import closed_loop_impedance, impedance_function
from .passivity import colgate_condition, energy_generating_bands, is_passive
from .stability import (
    DelaySearch,
    closed_loop_poles,
    continuous_oracle,
    delay_search,
    is_stable,
    largest_delay_s,
    longest_sample_period_s,
    lowest_cutoff_rad_s,
    max_pole_modulus,
    stability_report,
    stability_verdict,
)

__all__ = [
    "ORDERS",
    "DelaySearch",
    "DiscreteLoop",
    "EffectiveImpedances",
    "PoleWarning",
    "closed_loop_impedance",
    "closed_loop_poles",
    "colgate_condition",
    "continuous_oracle",
    "delay_search",
    "is_stable",
    "largest_delay_s",
    "longest_sample_period_s",
    "lowest_cutoff_rad_s",
    "max_pole_modulus",
    "stability_report",
    "stability_verdict",
    "damper_low_frequency_mass",
    "damping_bandwidth",
    "discrete_loop",
    "effective_impedances",
    "energy_generating_bands",
    "high_frequency_damping",
    "impedance_frd",
    "impedance_function",
    "is_passive",
    "low_frequency_damping",
    "stability_margin",
    "stiffness_bandwidth",
    "unwrap_phase",
]
