"""Scenes: the one description of an experiment, shared by theory, simulation and capture.

A scene is a YAML mapping (``config/scenes/*.yaml``) or the same mapping built in code
(:meth:`Scene.from_dict`). It is validated at the door against
``workflow/schemas/scene.schema.yaml`` and against each named effect's own parameter schema;
every refusal names the file, the field and the fix.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import math
import warnings
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, fields, replace
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import yaml

from . import _yaml
from .effects import REGISTRY, Delay, Effect, EffectError, Sampling, VelocityFilter
from .exceptions import SceneError, StabilityWarning
from .validation import (
    MAX_SCENE_MAGNITUDE,
    bounded,
    check_schema,
    check_structure,
    load_yaml,
)

__all__ = [
    "Device",
    "Environment",
    "Scene",
    "SceneError",
    "StabilityWarning",
    "load_scene",
    "scene_schema",
]


@cache
def scene_schema() -> dict[str, Any]:
    """Return the scene JSON schema (shipped with the package, linked from workflow/schemas)."""
    text = resources.files("hapfid").joinpath("schemas/scene.schema.yaml").read_text()
    return _yaml.safe_load(text)


@dataclass(frozen=True)
class Device:
    """The haptic device: mass ``m`` (kg) and viscous damping ``b`` (N s/m).

    Attributes
    ----------
    mass_kg : float
        Device mass m in kg (> 0).
    damping_Ns_per_m : float
        Device viscous damping b in N s/m (>= 0).

    """

    mass_kg: float
    damping_Ns_per_m: float


@dataclass(frozen=True)
class Environment:
    """The virtual environment: spring, damper or spring-damper with ``K`` and ``B``.

    Attributes
    ----------
    type : {"spring", "damper", "spring_damper"}
        The virtual environment.
    stiffness_N_per_m : float
        Virtual stiffness K in N/m (0 for a damper).
    damping_Ns_per_m : float
        Virtual damping B in N s/m (0 for a spring).

    """

    type: str
    stiffness_N_per_m: float = 0.0
    damping_Ns_per_m: float = 0.0


_ENV_FIELDS = {
    "spring": ("stiffness_N_per_m",),
    "damper": ("damping_Ns_per_m",),
    "spring_damper": ("stiffness_N_per_m", "damping_Ns_per_m"),
}


@dataclass(frozen=True, repr=False)
class Scene:
    """A validated scene. Build with :func:`load_scene` or :meth:`Scene.from_dict`.

    Attributes
    ----------
    name, description : str
        Identifier and free text.
    device : Device
    environment : Environment
    sample_period_s : float
        The render loop's sample period T.
    effects : tuple of Effect
        Exactly the effects the scene names, in the order it names them.
    excitation : dict
        Exogenous force settings (defaults filled in).
    band : dict
        Analysis band (defaults filled in).
    source : str
        Where the scene came from (file path or ``"<dict>"``), for messages and provenance.
    mapping : dict
        The scene mapping as given (without variants), for provenance and round trips.
    variant_specs : tuple of dict
        The scene file's ``variants`` (label, id, dotted overrides), in file order.

    """

    name: str
    description: str
    device: Device
    environment: Environment
    sample_period_s: float
    effects: tuple[Effect, ...]
    excitation: dict[str, Any]
    band: dict[str, Any]
    source: str = "<dict>"
    mapping: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)
    variant_specs: tuple[dict[str, Any], ...] = field(default=(), compare=False, repr=False)

    # --- construction ----------------------------------------------------------------
    @classmethod
    def from_dict(cls, mapping: Mapping[str, Any], source: str = "<dict>") -> Scene:
        """Validate a scene mapping (the same mapping as the YAML) and build the scene.

        Parameters
        ----------
        mapping : Mapping
            The scene, as in ``config/scenes/*.yaml``.
        source : str, optional
            Name used in error messages (a file path, or ``"<dict>"``).

        Raises
        ------
        SceneError
            Naming the source, the field and the fix.

        """
        if not isinstance(mapping, Mapping):
            raise SceneError(f"{source}: a scene must be a mapping, got {type(mapping).__name__}")
        check_structure(mapping, source, SceneError, max_magnitude=MAX_SCENE_MAGNITUDE)
        data = copy.deepcopy(dict(mapping))
        _validate_schema(data, source)
        variants = tuple(data.pop("variants", []) or [])
        _check_variant_ids(variants, source)
        try:
            built = _build(data, source)
        except (ArithmeticError, ValueError, TypeError) as exc:
            if isinstance(exc, SceneError):
                raise
            raise SceneError(bounded(f"{source}: a value is out of range for this scene "
                                     f"({exc}); check magnitudes and SI units")) from None
        scene = replace(built, variant_specs=variants)
        # Every variant is a scene too: build each now, so a bad `set` value is refused with
        # its file and variant at load, not when a figure first asks for the variant.
        for i, _ in enumerate(variants):
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", StabilityWarning)
                    next(itertools.islice(scene.variants(), i, None))
            except SceneError as exc:
                raise SceneError(bounded(f"{source}: variants.{i}: {exc}")) from None
        return scene

    def to_dict(self) -> dict[str, Any]:
        """Return the scene mapping (without variants); ``from_dict`` of it is this scene."""
        return copy.deepcopy(self.mapping)

    def with_values(self, updates: Mapping[str, Any], name: str | None = None) -> Scene:
        """Return a new scene with dotted-path fields replaced, re-validated.

        Parameters
        ----------
        updates : Mapping
            ``{"effects.delay.delay_s": 0.01, "environment.stiffness_N_per_m": 75}``. Setting
            ``"effects.NAME"`` to ``None`` removes that effect.
        name : str, optional
            Name of the new scene (default: unchanged).

        """
        data = self.to_dict()
        for path, value in updates.items():
            _set_dotted(data, path, value, self.source)
        if name is not None:
            data["name"] = name
        return Scene.from_dict(data, source=f"{self.source} [{', '.join(updates)}]")

    def variants(self) -> Iterator[tuple[str, Scene]]:
        """Yield ``(label, scene)`` for each variant; the scene itself if it has none."""
        if not self.variant_specs:
            yield self.name, self
            return
        for spec in self.variant_specs:
            name = f"{self.name}-{spec['id']}" if "id" in spec else None
            yield spec["label"], self.with_values(spec["set"], name=name)

    def variant(self, name: str) -> Scene:
        """Return the variant scene called ``name`` (``"{base}-{id}"``) or the scene itself.

        Parameters
        ----------
        name : str
            ``"{base}-{id}"`` of one of the scene's variants, or the scene's own name.

        """
        for _, scene in self.variants():
            if scene.name == name:
                return scene
        raise SceneError(f"{self.source}: no variant named {name!r} (ids give '{self.name}-ID')")

    # --- views -------------------------------------------------------------------------
    def effect(self, name: str) -> Effect | None:
        """Return the named effect, or ``None`` if the scene does not call for it.

        Parameters
        ----------
        name : str
            An effect name (``"delay"``, ``"velocity_filter"``, ...).

        """
        return next((e for e in self.effects if e.name == name), None)

    def has(self, name: str) -> bool:
        """Whether the scene names effect ``name``.

        Parameters
        ----------
        name : str
            An effect name (``"delay"``, ``"velocity_filter"``, ...).

        """
        return self.effect(name) is not None

    @property
    def effect_names(self) -> tuple[str, ...]:
        """Names of the scene's effects, in scene order."""
        return tuple(e.name for e in self.effects)

    @property
    def is_linear(self) -> bool:
        """True when every named effect is linear (fast linear-system path applies)."""
        return all(e.linear for e in self.effects)

    @property
    def m(self) -> float:
        """Device mass in kg."""
        return self.device.mass_kg

    @property
    def b(self) -> float:
        """Device damping in N s/m."""
        return self.device.damping_Ns_per_m

    @property
    def K(self) -> float:
        """Virtual stiffness in N/m (0 for a damper)."""
        return self.environment.stiffness_N_per_m

    @property
    def B(self) -> float:
        """Virtual damping in N s/m (0 for a spring)."""
        return self.environment.damping_Ns_per_m

    @property
    def cutoff_rad_s(self) -> float:
        """Velocity-filter cut-off in rad/s; ``inf`` when the scene has no filter."""
        f = self.effect(VelocityFilter.name)
        return f.cutoff_rad_s if isinstance(f, VelocityFilter) else math.inf

    @property
    def delay_s(self) -> float:
        """External delay t_d in s (0 when the scene has no delay effect)."""
        d = self.effect(Delay.name)
        return d.delay_s if isinstance(d, Delay) else 0.0

    @property
    def total_delay_s(self) -> float:
        """Total loop delay tau = T/2 (if sampled) + t_d, as in the continuous model."""
        half = self.sample_period_s / 2.0 if self.has(Sampling.name) else 0.0
        return half + self.delay_s

    def omega_grid(self) -> np.ndarray:
        """The scene's log-spaced analysis grid in rad/s."""
        b = self.band
        return np.geomspace(b["omega_min_rad_s"], b["omega_max_rad_s"], b["n_points"])

    # --- tables and notebooks ---------------------------------------------------------
    #: Unit of each column of :meth:`to_frame` (``""``: dimensionless; None: text).
    FRAME_UNITS: ClassVar[dict[str, str | None]] = {
        "name": None, "description": None, "mass_kg": "kg", "device_damping_Ns_per_m": "N s/m",
        "environment": None, "stiffness_N_per_m": "N/m", "damping_Ns_per_m": "N s/m",
        "sample_period_s": "s", "cutoff_rad_s": "rad/s", "delay_s": "s",
        "total_delay_s": "s", "effects": None, "sha256": None, "source": None,
        "scene_json": None,
    }

    def to_frame(self) -> Any:
        """The scene as a one-row table; ``pd.concat`` of several is a table of scenes.

        Returns
        -------
        pandas.DataFrame
            The device (``mass_kg``, ``device_damping_Ns_per_m``), the environment
            (``stiffness_N_per_m``, ``damping_Ns_per_m``), ``sample_period_s``,
            ``cutoff_rad_s`` (inf without a filter), ``delay_s``, ``total_delay_s``, the
            effects' names, the scene's hash and its whole mapping as JSON (``scene_json``,
            variants included); units in the names and in ``frame.attrs["units"]``.
            :meth:`from_frame` of it (or of its parquet file) gives the scenes back.

        """
        import json

        from ._frames import frame

        mapping = self.to_dict()
        if self.variant_specs:
            mapping["variants"] = copy.deepcopy(list(self.variant_specs))
        row = {
            "name": [self.name], "description": [self.description], "mass_kg": [self.m],
            "device_damping_Ns_per_m": [self.b], "environment": [self.environment.type],
            "stiffness_N_per_m": [self.K], "damping_Ns_per_m": [self.B],
            "sample_period_s": [self.sample_period_s], "cutoff_rad_s": [self.cutoff_rad_s],
            "delay_s": [self.delay_s], "total_delay_s": [self.total_delay_s],
            "effects": [",".join(self.effect_names)], "sha256": [self.sha256()],
            "source": [self.source], "scene_json": [json.dumps(mapping)],  # unsorted (effect order)
        }
        return frame(row, self.FRAME_UNITS)

    @classmethod
    def from_frame(cls, frame: Any) -> list[Scene]:
        """The scenes of a :meth:`to_frame` table (one per row), re-validated.

        Parameters
        ----------
        frame : pandas.DataFrame
            Rows written by :meth:`to_frame` (``scene_json`` and ``source`` are read).

        Returns
        -------
        list of Scene

        """
        import json

        return [cls.from_dict(json.loads(r["scene_json"]), source=str(r["source"]))
                for _, r in frame.iterrows()]

    def _summary(self) -> list[tuple[str, str]]:
        from ._frames import quantity

        env = self.environment
        parts = [f"K = {quantity(self.K, 'N/m')}"] if env.type != "damper" else []
        if env.type != "spring":
            parts.append(f"B = {quantity(self.B, 'N s/m')}")
        effects = []
        for e in self.effects:
            params = ", ".join(f"{quantity(getattr(e, f.name))}" for f in fields(e))
            effects.append(f"{e.name}({params})" if params else e.name)
        return [
            ("device", f"m = {quantity(self.m, 'kg')}, b = {quantity(self.b, 'N s/m')}"),
            ("environment", f"{env.type}: {', '.join(parts)}"),
            ("render", f"T = {quantity(self.sample_period_s, 's')}"),
            ("effects", ", ".join(effects) if effects else "none (the ideal display)"),
        ]

    def __repr__(self) -> str:
        inner = "; ".join(f"{k} {v}" for k, v in self._summary())
        return f"Scene({self.name!r}; {inner})"

    def _repr_html_(self) -> str:
        from ._frames import summary_html

        rows = self._summary()
        if self.description:
            rows = [("description", self.description), *rows]
        return summary_html(f"Scene {self.name}", rows)

    def sha256(self) -> str:
        """Hash of the canonical scene mapping (independent of file formatting)."""
        text = yaml.safe_dump(self.mapping, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()


def load_scene(path: str | Path) -> Scene:
    """Load and validate a scene YAML file.

    Parameters
    ----------
    path : str or Path
        A scene file, e.g. ``config/scenes/fig05_spring_damper.yaml``.

    Returns
    -------
    Scene

    Raises
    ------
    SceneError
        If the file is missing, not YAML, or not a valid scene (the message names the file,
        the field and the fix).

    """
    path = Path(path)
    data = load_yaml(path, SceneError, "scene file")
    return Scene.from_dict(data if data is not None else {}, source=str(path))


# --- validation and building ------------------------------------------------------------
def _validate_schema(data: dict[str, Any], source: str) -> None:
    check_schema(data, scene_schema(), source, SceneError, hint=_hint)


def _check_variant_ids(variants: tuple[dict[str, Any], ...], source: str) -> None:
    """Refuse two variants with one id: one scene name, one capture folder for both."""
    seen: dict[str, int] = {}
    for i, spec in enumerate(variants):
        if "id" in spec and spec["id"] in seen:
            raise SceneError(
                f"{source}: field variants.{i}.id: {spec['id']!r} is also the id of variants."
                f"{seen[spec['id']]} (both would be one scene and share one capture folder): "
                "give each variant its own id")
        seen.setdefault(spec.get("id"), i)


def _hint(err: Any) -> str:
    if err.validator == "required":
        return "see workflow/schemas/scene.schema.yaml for its meaning and unit"
    if err.validator == "additionalProperties":
        return "names carry their SI unit, e.g. mass_kg"
    if err.validator == "type" and err.validator_value == "integer":
        return "write a whole number, e.g. 2000, not 2000.0"
    if err.validator == "pattern" and list(err.absolute_path) == ["name"]:
        return ("a scene name is a file name: letters, digits, '_', '.', '-', starting with a "
                "letter or digit, at most 100 characters")
    return ""


def _build(data: dict[str, Any], source: str) -> Scene:
    schema_props = scene_schema()["properties"]
    env = data["environment"]
    for needed in _ENV_FIELDS[env["type"]]:
        if needed not in env:
            raise SceneError(
                f"{source}: field environment.{needed} is required for a {env['type']} "
                "environment (add it, in SI units)"
            )
    for extra in set(env) - {"type", *_ENV_FIELDS[env["type"]]}:
        raise SceneError(
            f"{source}: field environment.{extra} has no meaning for a {env['type']} "
            f"environment (remove it, or set environment.type to spring_damper)"
        )
    T = float((data.get("render") or {}).get("sample_period_s", 0.001))
    effects = tuple(_build_effect(n, p, T, source) for n, p in (data.get("effects") or {}).items())
    scene = Scene(
        name=data["name"],
        description=data.get("description", ""),
        device=Device(**data["device"]),
        environment=Environment(**env),
        sample_period_s=T,
        effects=effects,
        excitation=_with_defaults(data.get("excitation"), schema_props["excitation"]),
        band=_with_defaults(data.get("band"), schema_props["band"]),
        source=source,
        mapping=data,
    )
    _check_consistency(scene)
    return scene


def _build_effect(name: str, params: Any, T: float, source: str) -> Effect:
    cls = REGISTRY.get(name)
    if cls is None:
        raise SceneError(
            f"{source}: field effects.{name}: unknown effect '{name}' "
            f"(known effects: {', '.join(sorted(REGISTRY))})"
        )
    params = params or {}
    check_schema(params, cls.params_schema, source, SceneError, prefix=("effects", name),
                 hint=_hint)
    try:
        return cls.from_params(params, T)
    except EffectError as exc:
        raise SceneError(f"{source}: field {exc}") from exc


def _check_consistency(scene: Scene) -> None:
    src = scene.source
    band = scene.band
    if band["omega_max_rad_s"] <= band["omega_min_rad_s"]:
        raise SceneError(
            f"{src}: field band.omega_max_rad_s ({band['omega_max_rad_s']}) must exceed "
            f"band.omega_min_rad_s ({band['omega_min_rad_s']})"
        )
    _check_excitation(scene)
    delay = scene.effect(Delay.name)
    if scene.has(Sampling.name) and isinstance(delay, Delay):
        try:
            delay.samples(scene.sample_period_s)
        except EffectError as exc:
            raise SceneError(f"{src}: field {exc}") from exc
    margin = scene.b + scene.B - scene.K * scene.total_delay_s
    if margin <= 0:
        warnings.warn(
            f"{src}: beyond the stability boundary K (T/2 + t_d) < b + B: "
            f"K tau = {scene.K * scene.total_delay_s:.4g} N s/m >= b + B = "
            f"{scene.b + scene.B:.4g} N s/m (tau = {scene.total_delay_s:.4g} s); the uncoupled "
            "display may be unstable (this is the continuous oracle: `hapfid margin` gives the "
            "exact verdict of the sampled loop and the margins)",
            StabilityWarning,
            stacklevel=4,
        )


#: Excitation frequencies each type uses: the defaults count only where the type uses them.
_EXCITATION_FREQUENCIES = {"chirp": ("f_start_hz", "f_stop_hz"), "sine": ("frequency_hz",),
                           "multisine": ("f_start_hz", "f_stop_hz")}


def _check_excitation(scene: Scene) -> None:
    """Every excitation frequency below the render loop's Nyquist frequency ``1 / (2 T)``.

    Above it the sampled force aliases: a 2000 Hz sine at T = 1 ms excites 2.8e-12 N rms, and
    a white-noise low-pass at ``f_stop_hz`` above Nyquist failed inside the simulator.
    """
    exc, given = scene.excitation, scene.mapping.get("excitation") or {}
    used = set(_EXCITATION_FREQUENCIES.get(exc["type"], ())) | (
        {"f_stop_hz"} & set(given) if exc["type"] == "white_noise" else set())
    nyquist = 0.5 / scene.sample_period_s
    for key in sorted(used):
        if exc[key] >= nyquist:
            origin = "" if key in given else " (its default)"
            raise SceneError(
                f"{scene.source}: field excitation.{key}: {exc[key]:g} Hz{origin} is not below "
                f"the Nyquist frequency {nyquist:g} Hz of render.sample_period_s = "
                f"{scene.sample_period_s:g} s (give a lower frequency or a shorter period)")
    if exc["type"] in ("chirp", "multisine") and exc["f_start_hz"] >= exc["f_stop_hz"]:
        raise SceneError(
            f"{scene.source}: field excitation.f_start_hz: {exc['f_start_hz']:g} Hz must be "
            f"below excitation.f_stop_hz ({exc['f_stop_hz']:g} Hz)")


def _with_defaults(given: dict[str, Any] | None, schema: dict[str, Any]) -> dict[str, Any]:
    out = {k: v["default"] for k, v in schema["properties"].items() if "default" in v}
    out.update(given or {})
    return out


def _set_dotted(data: dict[str, Any], path: str, value: Any, source: str) -> None:
    keys = path.split(".")
    node = data
    for key in keys[:-1]:
        child = node.get(key)
        if child is None:
            child = node[key] = {}
        if not isinstance(child, dict):
            raise SceneError(f"{source}: variant path {path}: {key} is not a mapping")
        node = child
    if value is None and keys[0] == "effects":
        node.pop(keys[-1], None)
    else:
        node[keys[-1]] = value
