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

* ``stage``, ``coefficients``, ``disturbance``, ``stepper``, ``kernel``: its place and step
  in the time-domain simulation (:mod:`hapfid.simulate`): the signal it acts on in the sampled
  loop, its transfer function there (linear path), an additive sequence (sensor noise), a
  stateful per-sample map (sample-by-sample path), and the same step as a compilable
  function with its parameter and state arrays (compiled path, :class:`Kernel`).

* ``blocks``: its block(s) in the scene's block diagram (Figs. 1b and 9), by stage and model.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import numpy as np

from ..exceptions import EffectError

__all__ = ["STAGES", "Effect", "EffectError", "Kernel", "SimContext", "Stage", "by_stage",
           "number_param_schema"]

ImpedanceRole = Literal["factor", "none", "excluded"]
#: Where an effect acts in the sampled loop, in signal order: on the measured position
#: (``sensor``), on the velocity estimate (``velocity``), on the virtual-environment force
#: (``feedback``), on the actuator command (``actuator``) or inside the device (``plant``).
Stage = Literal["sensor", "velocity", "feedback", "actuator", "plant"]
#: The stages in signal order around the loop (plant last: it closes the loop).
STAGES: tuple[Stage, ...] = ("sensor", "velocity", "feedback", "actuator", "plant")


@dataclass(frozen=True)
class SimContext:
    """What an effect's simulation hooks may use: the clock, the run length, the device.

    ``rng`` is the effect's own generator (spawned from the run seed), so each random effect
    draws the same sequence on the linear and the sample-by-sample path.

    Attributes
    ----------
    sample_period_s : float
        Sample period T in s.
    n_samples : int
        Length of the run in samples.
    mass_kg : float
        Device mass m in kg.
    damping_Ns_per_m : float
        Device damping b in N s/m.
    rng : numpy.random.Generator
        The effect's own generator, spawned from the run seed.

    """

    sample_period_s: float
    n_samples: int
    mass_kg: float
    damping_Ns_per_m: float
    rng: np.random.Generator


@dataclass(frozen=True)
class Kernel:
    """An effect's per-sample step for the compiled path: a function and its arrays.

    ``step`` is a module-level function written in the subset of Python that numba compiles
    (floats, ``math``, indexing of the two arrays, inner functions; no other globals), so the
    compiled path can JIT it with a fixed signature and cache it on disk. It must perform the
    same floating-point operations, in the same order, as the effect's ``stepper``: the
    sample-by-sample path is the reference the compiled path is tested against. Signatures:

    * sensor, velocity, feedback and actuator stages:
      ``step(value, k, params, state) -> value`` with ``k`` the sample index (int);
    * plant stage: ``step(x, v, force, params, state) -> (x, v)``, advancing the device over
      one sample with ``force`` held.

    ``params`` holds constants and ``state`` the initial state (the display at rest), both
    one-dimensional float64 arrays (possibly empty); the step may update ``state`` in place.
    The step only indexes them (``p[i]``, ``s[i] = ...``; no ``len``, no slices): compiled,
    they arrive as raw float64 pointers, which a call passes without reference counting.
    ``step = None`` means the effect does nothing at its stage (e.g. a zero delay), so the
    compiled loop skips it.

    Attributes
    ----------
    step : callable or None
        The numba-compilable step (signatures above), or None when the effect does nothing.
    params : ndarray
        Constants of the step (float64, one-dimensional, possibly empty).
    state : ndarray
        Initial state, the display at rest (float64); the step updates it in place.

    """

    step: Callable[..., Any] | None
    params: np.ndarray = field(default_factory=lambda: np.zeros(0))
    state: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        for name in ("params", "state"):
            value = np.ascontiguousarray(getattr(self, name), dtype=np.float64).reshape(-1)
            object.__setattr__(self, name, value)


def number_param_schema(field: str, description: str, bound: str = "minimum") -> dict[str, Any]:
    """Parameter schema of an effect with one required number ``field`` bounded below by 0.

    ``bound`` is ``"minimum"`` (>= 0) or ``"exclusiveMinimum"`` (> 0).

    Parameters
    ----------
    field : str
        The parameter's name (unit-suffixed, e.g. ``"delay_s"``).
    description : str
        Its description in the scene schema.
    bound : {"minimum", "exclusiveMinimum"}, optional
        ``"minimum"`` allows 0, ``"exclusiveMinimum"`` requires a value > 0.

    """
    return {
        "type": "object",
        "additionalProperties": False,
        "required": [field],
        "properties": {field: {"type": "number", bound: 0, "description": description}},
    }


@dataclass(frozen=True)
class Effect:
    """Base class of all effects; subclasses are frozen dataclasses of their parameters."""

    name: ClassVar[str] = ""
    linear: ClassVar[bool] = True
    impedance_role: ClassVar[ImpedanceRole] = "factor"
    stage: ClassVar[Stage] = "feedback"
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
        """Factor on the whole virtual-environment feedback path at Laplace variable ``s``.

        Parameters
        ----------
        s : ndarray of complex
            Laplace variable, ``j omega``.
        sample_period_s : float
            The scene's sample period T in s.

        """
        return 1.0

    def velocity_factor(self, s: np.ndarray) -> np.ndarray | float:
        """Factor on the velocity estimate only (the damper path).

        Parameters
        ----------
        s : ndarray of complex
            Laplace variable, ``j omega``.

        """
        return 1.0

    # --- hybrid model (paper Appendix, eq. 22-24) ----------------------------------------
    def feedback_factor_z(self, z: np.ndarray, sample_period_s: float) -> np.ndarray | float:
        """Factor on the discrete feedback path at ``z = exp(j omega T)``.

        Parameters
        ----------
        z : ndarray of complex
            ``exp(j omega T)``.
        sample_period_s : float
            The scene's sample period T in s.

        """
        return 1.0

    def velocity_factor_z(self, z: np.ndarray, sample_period_s: float) -> np.ndarray | float:
        """Factor on the discrete velocity estimate (after the backward difference).

        Parameters
        ----------
        z : ndarray of complex
            ``exp(j omega T)``.
        sample_period_s : float
            The scene's sample period T in s.

        """
        return 1.0

    # --- time-domain simulation (hapfid.simulate) ------------------------------------------
    def coefficients(self, sample_period_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Linear path: the effect on its stage signal as ``(num, den)`` in powers of ``z^-1``.

        Evaluated at ``z = exp(j omega T)`` it equals ``feedback_factor_z`` (feedback stage)
        or ``velocity_factor_z`` (velocity stage); a test holds every effect to that.

        Parameters
        ----------
        sample_period_s : float
            The scene's sample period T in s.

        """
        return np.ones(1), np.ones(1)

    def coefficients_mp(self, sample_period_s: float, mp: Any) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`coefficients` in extended precision: object arrays of ``mp.mpf``.

        The stability verdict near the unit circle (:mod:`hapfid.theory.stability`, decision
        0150) builds the loop polynomial from these at ``mp``'s working precision. This
        default converts :meth:`coefficients` exactly, which is right only where those are
        exact in double (ones, zeros, a delay's ``z^-k``); an effect whose coefficients are
        rounded (a ``1 / T``, an ``exp``) overrides it.

        Parameters
        ----------
        sample_period_s : float
            The scene's sample period T in s.
        mp : mpmath context
            The context (``mpmath.mp``) at the working precision.

        """
        num, den = self.coefficients(sample_period_s)
        return (np.array([mp.mpf(float(c)) for c in num], dtype=object),
                np.array([mp.mpf(float(c)) for c in den], dtype=object))

    def disturbance(self, ctx: SimContext) -> np.ndarray | None:
        """Linear path: a sequence added to the stage signal (one value per sample), or None.

        Parameters
        ----------
        ctx : SimContext
            The run: clock, length, device and the effect's random generator.

        """
        return None

    def stepper(self, ctx: SimContext) -> Callable[..., Any]:
        """Sample-by-sample path: a stateful map called once per sample, in sample order.

        On the sensor, velocity, feedback and actuator stages it maps the stage signal
        (a float) to its new value; on the plant stage it is ``(x, v, force) -> (x, v)``,
        advancing the device over one sample with ``force`` held.

        Parameters
        ----------
        ctx : SimContext
            The run: clock, length, device and the effect's random generator.

        """
        return _identity

    def kernel(self, ctx: SimContext) -> Kernel | None:
        """Compiled path: the ``stepper`` as a :class:`Kernel`, or None if it has none.

        An effect without a simulation step of its own has nothing to compile (a skipped
        kernel); one with a ``stepper`` but no ``kernel`` keeps its scenes on the
        sample-by-sample path.

        Parameters
        ----------
        ctx : SimContext
            The run: clock, length, device and the effect's random generator.

        """
        if type(self).stepper is Effect.stepper:
            return Kernel(None)
        return None

    # --- block diagram (hapfid.diagram) ------------------------------------------------------
    def blocks(self, model: str, sample_period_s: float) -> list[tuple[Stage, str]]:
        """Its block(s) in the diagram for ``model``: ``(stage, label)`` in signal order.

        Parameters
        ----------
        model : {"continuous", "hybrid"}
            The model the diagram draws (Fig. 1b or Fig. 9).
        sample_period_s : float
            The scene's sample period T in s.

        """
        return [(self.stage, self.name.replace("_", " "))]


def _identity(value: float) -> float:
    return value


def by_stage(effects: tuple[Effect, ...] | list[Effect]) -> dict[Stage, list[Effect]]:
    """Group effects by the stage they act on, each stage in scene order.

    The simulator assembles its loop and the diagram draws its blocks from this one grouping,
    so the two cannot disagree about what a scene contains.

    Parameters
    ----------
    effects : sequence of Effect
        A scene's effects, in scene order.

    """
    stages: dict[Stage, list[Effect]] = {s: [] for s in STAGES}
    for effect in effects:
        stages[effect.stage].append(effect)
    return stages
