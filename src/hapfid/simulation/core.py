"""``simulate``: the scene's sampled closed loop in the time domain (paper Fig. 9)."""

from __future__ import annotations

import math
import socket
from typing import Literal

import numpy as np
import pandas as pd

from ..capture.logs import CAPTURE_FORMAT, Capture
from ..effects import Effect, Sampling, SimContext, by_stage
from ..provenance import package_versions, provenance_record
from ..scene import Scene, SceneError
from . import compiled
from .excitation import excitation_force
from .linear import LoopPolynomials, run_linear
from .plant import Plant
from .stepwise import run_stepwise

__all__ = ["SIMULATOR_VERSION", "SimPath", "simulate"]

#: Bumped whenever the simulator's output for a given scene and seed changes.
SIMULATOR_VERSION = "1"
SimPath = Literal["auto", "linear", "stepwise", "compiled"]


def _stages(scene: Scene) -> dict[str, list[Effect]]:
    stages = by_stage(scene.effects)
    if len(stages["plant"]) > 1:
        names = [e.name for e in stages["plant"]]
        raise SceneError(
            f"{scene.source}: effects {names} all replace the device dynamics; keep one"
        )
    return stages


def _warn_if_unstable(scene: Scene, n: int) -> None:
    """Warn before simulating a display whose sampled loop has a pole outside the unit circle."""
    import warnings

    from ..exceptions import StabilityWarning
    from ..theory.stability import continuous_oracle, max_pole_modulus, stability_verdict

    verdict = stability_verdict(scene)
    if verdict == "stable":
        return
    rho = max_pole_modulus(scene)
    oracle = continuous_oracle(scene)
    growth = n * math.log10(rho) if rho > 1.0 else 0.0
    warnings.warn(
        f"{scene.source}: the sampled display is {verdict} (largest closed-loop pole |z| = "
        f"{rho:.6g}): this capture diverges, growing by up to 10^{growth:.3g} over its "
        f"{n} samples (continuous oracle b + B - K (T/2 + t_d) = "
        f"{oracle.margin_Ns_per_m:+.4g} N s/m). Run `hapfid margin {scene.source}` for the "
        "delay, sample period and cut-off that keep it stable",
        StabilityWarning,
        stacklevel=3,
    )


def simulate(
    scene: Scene,
    duration_s: float | None = None,
    seed: int | None = None,
    *,
    force: np.ndarray | None = None,
    path: SimPath = "auto",
    run: int | None = None,
) -> Capture:
    """Simulate the scene's haptic display, driven by its exogenous force, from rest.

    Only the effects the scene names are simulated. A scene whose effects are all linear
    runs on the fast path (rational filters in compiled code); any nonlinear effect
    (quantization, friction, saturation) selects the sample-by-sample loop, run compiled
    (:mod:`.compiled`, numba, the same outputs) when numba is installed and the run is long
    enough to repay its start-up, else in Python (:mod:`.stepwise`). All follow the
    timing convention of :mod:`hapfid.capture.logs`, which makes the loop the hybrid model with a
    held exogenous force.

    Parameters
    ----------
    scene : Scene
        Must name the ``sampling`` effect (the simulated display is sampled).
    duration_s : float, optional
        Run length (default: the scene's ``excitation.duration_s``); rounded to whole samples.
    seed : int, optional
        Seed of the excitation and of every random effect (default: ``excitation.seed``).
    force : ndarray, optional
        Use this exogenous force sequence (N, one value per sample) instead of the scene's
        excitation; ``duration_s`` is then its length.
    path : {"auto", "linear", "stepwise", "compiled"}
        Force a path; ``"linear"`` refuses a nonlinear scene, ``"compiled"`` needs numba.
        ``"auto"`` picks ``"compiled"`` for a nonlinear scene of at least
        :data:`.compiled.COMPILED_MIN_SAMPLES` samples, or of any length once the compiled
        loop is loaded in the process.
    run : int, optional
        Run number, recorded in the metadata.

    Returns
    -------
    Capture
        The :data:`hapfid.capture.logs.COLUMNS` and a provenance record with ``source: simulator``.

    Raises
    ------
    SceneError
        If the scene is not sampled, or ``path="linear"`` for a nonlinear scene.

    Warns
    -----
    StabilityWarning
        Before running, when the exact sampled loop is unstable (a closed-loop pole
        ``|z| >= 1``, :func:`hapfid.theory.stability.max_pole_modulus`): the capture diverges.
        :func:`hapfid.write_capture` refuses the non-finite samples such a run can reach.
    CompiledPathError
        If ``path="compiled"`` and numba is not installed or an effect has no kernel.

    Examples
    --------
    >>> import hapfid
    >>> scene = hapfid.Scene.from_dict({"name": "doc", "device": {"mass_kg": 0.1,
    ...     "damping_Ns_per_m": 0.1}, "environment": {"type": "spring",
    ...     "stiffness_N_per_m": 50.0}, "render": {"sample_period_s": 0.001},
    ...     "effects": {"sampling": {}}})
    >>> cap = hapfid.simulate(scene, duration_s=1.0, seed=1)
    >>> cap.data.columns.tolist()[:3], len(cap.data), cap.sample_period_s
    (['time_s', 'seq', 'position_m'], 1000, 0.001)

    """
    if not scene.has(Sampling.name):
        raise SceneError(
            f"{scene.source}: the simulator runs the sampled display; add 'sampling: {{}}' "
            "under effects"
        )
    T = scene.sample_period_s
    seed = int(scene.excitation["seed"] if seed is None else seed)
    given = force is not None
    if force is not None:
        force = np.asarray(force, dtype=float)
        n = force.size
    else:
        duration = float(scene.excitation["duration_s"] if duration_s is None else duration_s)
        if not (duration > 0 and math.isfinite(duration)):
            raise ValueError(f"duration_s = {duration}: give a finite run length > 0 s")
        n = max(1, round(duration / T))
    seeds = np.random.SeedSequence(seed).spawn(1 + len(scene.effects))
    if force is None:
        band = "f_stop_hz" in (scene.mapping.get("excitation") or {})
        force = excitation_force(scene.excitation, n, T, np.random.default_rng(seeds[0]), band)

    def context(i: int) -> SimContext:
        return SimContext(T, n, scene.m, scene.b, np.random.default_rng(seeds[1 + i]))

    stages = _stages(scene)
    index = {id(e): i for i, e in enumerate(scene.effects)}
    chosen = "linear" if (path == "auto" and scene.is_linear) else path
    kernels = None
    if chosen == "compiled" or (
        chosen == "auto"
        and (n >= compiled.COMPILED_MIN_SAMPLES or compiled.is_warm())
        and compiled.available()
    ):
        kernels = {
            s: [e.kernel(context(index[id(e)])) for e in effects] for s, effects in stages.items()
        }
        missing = [e.name for s, effects in stages.items()
                   for e, k in zip(effects, kernels[s], strict=True) if k is None]
        if missing and chosen == "compiled":
            raise compiled.CompiledPathError(
                f"{scene.source}: effects {missing} have no compiled kernel; use "
                "path='stepwise' (or 'auto')"
            )
        chosen = "stepwise" if missing else "compiled"
    if chosen == "auto":
        chosen = "stepwise"
    if chosen == "linear" and not scene.is_linear:
        raise SceneError(
            f"{scene.source}: path='linear' cannot run the nonlinear effects "
            f"{[e.name for e in scene.effects if not e.linear]} (use path='auto')"
        )
    _warn_if_unstable(scene, n)
    plant = Plant.from_device(scene.m, scene.b, T)
    if chosen == "linear":
        parts = [e.disturbance(context(index[id(e)])) for e in stages["sensor"]]
        parts = [p for p in parts if p is not None]
        disturbance = np.sum(parts, axis=0) if parts else None
        poly = LoopPolynomials(plant, scene.K, scene.B, stages)
        position, command = run_linear(poly, force, disturbance)
        flags = np.zeros(n, dtype=np.uint16)
    elif chosen == "stepwise":
        steppers = {
            s: [e.stepper(context(index[id(e)])) for e in effects] for s, effects in stages.items()
        }
        position, command, flags = run_stepwise(plant, scene.K, scene.B, steppers, force)
    elif chosen == "compiled":
        position, command, flags = compiled.run_compiled(plant, scene.K, scene.B, kernels, force)
    else:
        raise ValueError(
            f"path must be 'auto', 'linear', 'stepwise' or 'compiled', got {path!r}"
        )
    data = pd.DataFrame(
        {
            "time_s": np.arange(n) * T,
            "seq": np.arange(n, dtype=np.uint32),
            "position_m": position,
            "force_exogenous_N": force,
            "force_command_N": command,
            "flags": flags,
        }
    )
    info = {
        "format": CAPTURE_FORMAT,
        "source": "simulator",
        "simulator": {"version": SIMULATOR_VERSION, "path": chosen},
        "sample_period_s": T,
        "scene_name": scene.name,
        "scene_sha256": scene.sha256(),
        "scene": scene.to_dict(),
        "seed": seed,
        "run": run,
        "excitation": "given" if given else scene.excitation["type"],
        "host": socket.gethostname(),
        # A simulated run has no start time: its scene, seed and code make it, so the same
        # run is the same bytes whenever it is made (a device capture records its own).
        "start_time": None,
        "package_version": package_versions()["hapfid"],
    }
    record = provenance_record(
        rule="hapfid.simulate",
        params={"duration_s": n * T, "seed": seed, "path": chosen},
        extra={"capture": info},
    )
    record.pop("created")
    return Capture(data=data, metadata=record)
