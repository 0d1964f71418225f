"""The accuracy atlas of a display: characterized models over a grid of virtual environments.

For a scene's device and effects, every point of a grid of virtual stiffness ``K`` and damping
``B`` (and optionally of delay, velocity-filter cut-off and sample period) gets the optimal
mass-damper-spring model of its closed-loop impedance (paper section 5), its ADE, its relative
stiffness and damping errors, the exact sampled-data stability verdict, passivity on the band
and the paper's closed form ``b + B - K tau`` beside the characterized damping.

Two facts make a 100 x 100 map cheap:

* the closed-loop impedance is affine in the virtual environment, ``Z = Z0 + K Z_K + B Z_B``
  (the environment enters the loop linearly; checked at run time against a direct evaluation
  at a grid corner, else every point is evaluated on its own);
* the fits are batches of the certified Newton solver
  (:func:`hapfid.characterize.fast.solve_batch`, decision 0070), of at most
  :data:`BLOCK_POINTS` points each and cut by that size alone, so that the map does not depend
  on the number of processes (decision 0142); points it does not certify are refitted by
  cvxpy.

Stability comes from :func:`hapfid.theory.stability.max_pole_modulus` (batched over K, B).
Decisions: docs/decisions/0080-0081.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np

from .characterize.quadrature import Weight, characterization_grid
from .exceptions import CharacterizationError, SceneError
from .scene import Scene

__all__ = [
    "BLOCK_POINTS", "KNOBS", "accuracy_atlas", "atlas_scene", "design_limits",
    "format_design", "join_atlas", "parse_range",
]

#: Points fitted together in one Newton batch. A batch's results depend, in their last bits, on
#: the other points in it, so the map is cut into blocks by this size alone, never by the number
#: of processes: the same map on 1, 2 or 8 of them (decision 0142).
BLOCK_POINTS = 2000
#: Design knobs an atlas can sweep besides K and B: option name -> dotted scene path.
KNOBS = {
    "delay_s": "effects.delay.delay_s",
    "cutoff_rad_s": "effects.velocity_filter.cutoff_rad_s",
    "sample_period_s": "render.sample_period_s",
}


def parse_range(text: str, name: str = "range") -> np.ndarray:
    """``MIN:MAX:N`` (linear), ``MIN:MAX:N:log`` (geometric) or ``V1,V2,...`` values.

    Parameters
    ----------
    text : str
        The range as given on the command line.
    name : str, optional
        What the range is of (for the error message).

    Returns
    -------
    ndarray
        The values.

    """
    try:
        if ":" in text:
            parts = text.split(":")
            lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
            spacing = parts[3] if len(parts) > 3 else "linear"
            if n < 1 or spacing not in ("linear", "log") or len(parts) > 4:
                raise ValueError
            if spacing == "log":
                if lo <= 0 or hi <= 0:
                    raise ValueError
                return np.geomspace(lo, hi, n)
            return np.linspace(lo, hi, n)
        return np.array([float(v) for v in text.split(",")])
    except (ValueError, IndexError) as exc:
        raise SceneError(
            f"{name} = {text!r}: give MIN:MAX:N, MIN:MAX:N:log (positive bounds) or "
            "comma-separated values"
        ) from exc


def atlas_scene(scene: Scene, K: float, B: float, knobs: dict[str, float] | None = None) -> Scene:
    """The scene with a spring-damper environment ``(K, B)`` and the given design knobs.

    Parameters
    ----------
    scene : Scene
        The display (device and effects).
    K, B : float
        Virtual stiffness (N/m) and damping (N s/m).
    knobs : dict, optional
        Values for :data:`KNOBS` (e.g. ``{"delay_s": 0.01}``).

    """
    data = scene.to_dict()
    data["environment"] = {"type": "spring_damper", "stiffness_N_per_m": float(K),
                           "damping_Ns_per_m": float(B)}
    for knob, value in (knobs or {}).items():
        if knob not in KNOBS:
            raise SceneError(f"atlas knob {knob!r}: choose one of {', '.join(KNOBS)}")
        node = data
        *path, last = KNOBS[knob].split(".")
        for key in path:
            node = node.setdefault(key, {})
        node[last] = float(value)
        if knob == "cutoff_rad_s":
            node.pop("cutoff_hz", None)  # the filter takes one of the two
    return Scene.from_dict(data, source=f"{scene.source} [atlas]")


def _impedances(base: Scene, Ks: np.ndarray, Bs: np.ndarray, omega: np.ndarray,
                model: str) -> tuple[np.ndarray, bool]:
    """Z for every (K, B) of the flattened grid, by the affine form when it holds."""
    import warnings

    from .exceptions import StabilityWarning
    from .theory import closed_loop_impedance

    def Z_at(K: float, B: float) -> np.ndarray:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", StabilityWarning)
            return closed_loop_impedance(atlas_scene(base, K, B), omega, model)

    Z0 = Z_at(0.0, 0.0)
    ZK = Z_at(1.0, 0.0) - Z0
    ZB = Z_at(0.0, 1.0) - Z0
    K1, B1 = float(Ks.max()), float(Bs.max())
    direct = Z_at(K1, B1)
    affine = Z0 + K1 * ZK + B1 * ZB
    scale = np.abs(Z0) + K1 * np.abs(ZK) + B1 * np.abs(ZB)
    if np.all(np.abs(direct - affine) <= 1e-9 * scale):
        return _affine_Z((Z0, ZK, ZB), Ks, Bs), (Z0, ZK, ZB)
    return np.array([Z_at(K, B) for K, B in zip(Ks, Bs, strict=True)]), None


def _affine_Z(parts: tuple[np.ndarray, np.ndarray, np.ndarray], Ks: np.ndarray,
              Bs: np.ndarray) -> np.ndarray:
    Z0, ZK, ZB = parts
    return Z0[None, :] + Ks[:, None] * ZK[None, :] + Bs[:, None] * ZB[None, :]


def _fit_affine(parts, Ks, Bs, omega, weight, band_rad_s):
    """:func:`_fit_points` of the affine impedances of (Ks, Bs), built in the worker.

    The pool sends three impedance rows and the points, not the whole map.
    """
    return _fit_points(_affine_Z(parts, Ks, Bs), omega, weight, band_rad_s)


def _fit_points(Z: np.ndarray, omega: np.ndarray, weight: Weight,
                band_rad_s: tuple[float, float]):
    """Certified Newton fits of the rows of Z; the uncertified ones refitted by cvxpy."""
    import warnings

    from .characterize.fast import SOLVER_NAME, fit_mbk_batch, solve_batch
    from .exceptions import CharacterizationWarning, SolverFallbackWarning

    batch = solve_batch(Z, omega, weight, band_rad_s)  # fit_mbk's certificate (0144)
    params = batch.params.copy()
    ade, gap = batch.ade.copy(), batch.gap.copy()
    certified = batch.certified.copy()
    solver = np.full(len(Z), SOLVER_NAME, dtype=object)
    todo = np.flatnonzero(~certified)
    if todo.size:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SolverFallbackWarning)
            warnings.simplefilter("ignore", CharacterizationWarning)
            refits = fit_mbk_batch(Z[todo], omega, weight, band_rad_s)
        for i, fit in zip(todo, refits, strict=True):
            params[i], ade[i], solver[i] = fit.params, fit.ade, fit.solver
            gap[i] = fit.ade - fit.ade_lower_bound
            # a point the batch left open can certify alone (its rounding differs there)
            certified[i] = fit.solver == SOLVER_NAME
    return params, ade, gap, certified, solver, int(todo.size)


def _blocks(n: int) -> list[np.ndarray]:
    """Indices of the Newton batches of an ``n``-point map (decision 0142).

    ``ceil(n / BLOCK_POINTS)`` even, contiguous blocks: a map of 3060 points fits as two of 1530.
    """
    return np.array_split(np.arange(n), max(1, -(-n // BLOCK_POINTS)))


def _fit_all(Z: np.ndarray, omega: np.ndarray, weight: Weight,
             band_rad_s: tuple[float, float], workers: int, parts=None, Ks=None, Bs=None):
    """:func:`_fit_points` of each block (:func:`_blocks`), over up to ``workers`` processes."""
    blocks = _blocks(len(Z))
    if workers <= 1 or len(blocks) == 1 or callable(weight):  # a callable weight won't pickle
        results = [_fit_points(Z[i], omega, weight, band_rad_s) for i in blocks]
    else:
        from concurrent.futures import ProcessPoolExecutor

        # Forked workers inherit what this process has loaded: one point fitted here first
        # loads the compiled Newton kernels (~0.65 CPU-s) once, not once in every worker.
        _fit_points(Z[:1], omega, weight, band_rad_s)
        # affine rows give the same Z, bit for bit, built in the worker from three rows
        with ProcessPoolExecutor(max_workers=min(workers, len(blocks))) as pool:
            if parts is not None:
                jobs = [pool.submit(_fit_affine, parts, Ks[i], Bs[i], omega, weight, band_rad_s)
                        for i in blocks]
            else:
                jobs = [pool.submit(_fit_points, Z[i], omega, weight, band_rad_s)
                        for i in blocks]
            results = [job.result() for job in jobs]
    params, ade, gap, certified, solver, fallbacks = zip(*results, strict=True)
    return (np.concatenate(params), np.concatenate(ade), np.concatenate(gap),
            np.concatenate(certified), np.concatenate(solver), sum(fallbacks))


def accuracy_atlas(
    scene: Scene,
    stiffness_N_per_m: Sequence[float],
    damping_Ns_per_m: Sequence[float],
    *,
    band_rad_s: tuple[float, float] = (0.1, 1000.0),
    n_points: int = 1000,
    weight: Weight = "linear",
    model: Literal["continuous", "hybrid"] = "continuous",
    knobs: dict[str, Sequence[float]] | None = None,
    workers: int | None = None,
    chunk: tuple[int, int] | None = None,
) -> Any:
    """The accuracy atlas of a display: one row per (knobs, K, B) point.

    Parameters
    ----------
    scene : Scene
        The display; its environment is replaced by each grid point's spring-damper.
    stiffness_N_per_m, damping_Ns_per_m : sequence of float
        The grid of virtual stiffness (N/m) and damping (N s/m); K > 0 (the relative stiffness
        error divides by it).
    band_rad_s : (float, float), optional
        Characterization band in rad/s.
    n_points : int, optional
        Log-spaced grid size of the characterization.
    weight : {"linear", "log", "per_decade"} or callable, optional
        ADE weight (see :func:`hapfid.characterize.weight_values`).
    model : {"continuous", "hybrid"}, optional
        Impedance model (see :func:`hapfid.closed_loop_impedance`).
    knobs : dict of str to sequence of float, optional
        Design knobs swept around the grid (:data:`KNOBS`: ``delay_s``, ``cutoff_rad_s``,
        ``sample_period_s``); their Cartesian product, each with the whole K x B grid.
    workers : int, optional
        Processes for the fits (default: the CPUs, at most 2), one block of at most
        :data:`BLOCK_POINTS` points each at a time; the map does not depend on it.
    chunk : (int, int), optional
        ``(i, n)``: only chunk ``i`` of ``n`` contiguous slices of the points in (knob
        setting, K, B) order (one cluster job each; the chunks concatenate to the map).

    Returns
    -------
    pandas.DataFrame
        Columns: the knobs; ``K_N_per_m``, ``B_Ns_per_m`` (desired); ``M_fit_kg``,
        ``B_fit_Ns_per_m``, ``K_fit_N_per_m``, ``ade`` (characterized model and its ADE);
        ``rel_stiffness_error`` = K_fit / K - 1 and ``rel_damping_error`` = B_fit / B - 1
        (NaN where B = 0); ``B_closed_form_Ns_per_m`` = b + B - K tau and
        ``rel_closed_form_error`` = (B_fit - closed form) / closed form; ``stable``,
        ``max_pole_modulus`` (exact sampled-data poles; NaN without the sampling effect);
        ``passive_in_band`` (Re Z >= 0 on the band); ``certified``, ``ade_gap``, ``solver``.
        ``attrs`` hold the settings and timings.

    """
    import warnings

    import pandas as pd

    from .exceptions import StabilityWarning
    from .theory.stability import max_pole_modulus

    start = time.perf_counter()
    if workers is None:
        import os

        workers = min(2, os.cpu_count() or 1)
    K_grid = np.asarray(stiffness_N_per_m, dtype=float).ravel()
    B_grid = np.asarray(damping_Ns_per_m, dtype=float).ravel()
    if K_grid.size == 0 or B_grid.size == 0 or np.any(K_grid <= 0) or np.any(B_grid < 0):
        raise CharacterizationError(
            "atlas: give at least one stiffness > 0 N/m and one damping >= 0 N s/m "
            "(--stiffness MIN:MAX:N with MIN > 0)"
        )
    omega = characterization_grid(band_rad_s, n_points)
    K_all, B_all = (a.ravel() for a in np.meshgrid(K_grid, B_grid, indexing="ij"))
    knobs = dict(knobs or {})
    names = list(knobs)
    settings = list(itertools.product(*(np.asarray(knobs[k], dtype=float) for k in names)))
    # Chunk i of n: a contiguous slice of the points in (knob setting, K, B) order, so that
    # chunks are reproducible jobs (a cluster array) and concatenate to the whole map.
    total = len(settings) * K_all.size
    index, count = (0, 1) if chunk is None else (int(chunk[0]), int(chunk[1]))
    if not 0 <= index < count:
        raise CharacterizationError(f"atlas chunk {index}/{count}: need 0 <= I < N (--chunk I/N)")
    lo, hi = index * total // count, (index + 1) * total // count
    frames = []
    timings = {"impedance_s": 0.0, "fit_s": 0.0, "stability_s": 0.0, "fallbacks": 0}
    for number, values in enumerate(settings):
        first = number * K_all.size
        take = np.arange(max(lo, first), min(hi, first + K_all.size)) - first
        if take.size == 0:
            continue
        Kf, Bf = K_all[take], B_all[take]
        setting = dict(zip(names, values, strict=True))
        with warnings.catch_warnings():  # a corner beyond the margin is a point of the map
            warnings.simplefilter("ignore", StabilityWarning)
            base = atlas_scene(scene, K_grid[0], B_grid[0], setting)
        t0 = time.perf_counter()
        Z, parts = _impedances(base, Kf, Bf, omega, model)
        affine = parts is not None
        t1 = time.perf_counter()
        params, ade, gap, certified, solver, fallbacks = _fit_all(
            Z, omega, weight, band_rad_s, workers, parts, Kf, Bf)
        timings["fallbacks"] += fallbacks
        t2 = time.perf_counter()
        if base.has("sampling"):
            rho = np.asarray(max_pole_modulus(base, Kf, Bf), dtype=float).ravel()
        else:
            rho = np.full(Kf.size, np.nan)
        t3 = time.perf_counter()
        closed = base.b + Bf - Kf * base.total_delay_s
        with np.errstate(divide="ignore", invalid="ignore"):
            rel_B = np.where(Bf > 0, params[:, 1] / Bf - 1.0, np.nan)
            rel_cf = np.where(closed != 0, (params[:, 1] - closed) / closed, np.nan)
        inside = (omega >= band_rad_s[0]) & (omega <= band_rad_s[1])
        frame = pd.DataFrame({
            **{k: np.full(Kf.size, v) for k, v in setting.items()},
            "K_N_per_m": Kf, "B_Ns_per_m": Bf,
            "M_fit_kg": params[:, 0], "B_fit_Ns_per_m": params[:, 1],
            "K_fit_N_per_m": params[:, 2], "ade": ade,
            "rel_stiffness_error": params[:, 2] / Kf - 1.0, "rel_damping_error": rel_B,
            "B_closed_form_Ns_per_m": closed, "rel_closed_form_error": rel_cf,
            # Without the sampling effect there are no exact poles: the verdict is missing (NA).
            "stable": pd.array(np.where(np.isnan(rho), None, rho < 1.0), dtype="boolean"),
            "max_pole_modulus": rho,
            "passive_in_band": np.all(Z[:, inside].real >= 0, axis=1),
            "certified": certified, "ade_gap": gap, "solver": solver,
            "affine_impedance": affine,
        })
        frames.append(frame)
        timings["impedance_s"] += t1 - t0
        timings["fit_s"] += t2 - t1
        timings["stability_s"] += t3 - t2
    if not frames:
        raise CharacterizationError(f"atlas chunk {index}/{count} holds no point of {total}")
    out = pd.concat(frames, ignore_index=True)
    out.attrs.update({
        "scene": scene.name, "band_rad_s": list(band_rad_s), "n_points": int(n_points),
        "weight": weight if isinstance(weight, str) else "callable", "model": model,
        "device_mass_kg": scene.m, "device_damping_Ns_per_m": scene.b,
        "chunk": [index, count], "points_in_map": total,
        "wall_s": time.perf_counter() - start, **timings,
    })
    return out


def join_atlas(parts: Sequence[Any]) -> Any:
    """The whole map from its chunk tables (:func:`accuracy_atlas` with ``chunk=(i, n)``).

    Parameters
    ----------
    parts : sequence of pandas.DataFrame
        Chunk tables, in any order; together they must be chunks ``0 .. n-1`` of one map,
        each exactly once.

    Returns
    -------
    pandas.DataFrame
        The map's rows in (knob setting, K, B) order, as one :func:`accuracy_atlas` call
        gives them (to rounding: the batched fit's arithmetic depends on the batch, measured
        within 1e-13 relative); its attrs are the first chunk's, with ``chunk = [0, 1]`` and
        the timings and cvxpy fallbacks summed over the chunks.

    Raises
    ------
    CharacterizationError
        When chunks are missing, repeated, of different maps, or do not add up to the map.
    """
    if not parts:
        raise CharacterizationError("join_atlas: no chunk tables given")
    count = int(parts[0].attrs["chunk"][1])
    order = sorted(parts, key=lambda t: int(t.attrs["chunk"][0]))
    indices = [int(t.attrs["chunk"][0]) for t in order]
    if indices != list(range(count)) or any(int(t.attrs["chunk"][1]) != count for t in order):
        raise CharacterizationError(
            f"join_atlas: chunks {indices} of {count}: give every chunk 0..{count - 1} once "
            "(rerun the missing atlas chunk jobs)"
        )
    keys = ("scene", "band_rad_s", "n_points", "weight", "model", "points_in_map")
    first = order[0].attrs
    for table in order[1:]:
        differing = [k for k in keys if table.attrs.get(k) != first.get(k)]
        if differing:
            raise CharacterizationError(
                f"join_atlas: chunk {table.attrs['chunk'][0]} is of another map "
                f"(differs in {', '.join(differing)}): rerun it with the map's settings"
            )
    import pandas as pd

    whole = pd.concat(order, ignore_index=True)
    if len(whole) != int(first["points_in_map"]):
        raise CharacterizationError(
            f"join_atlas: {len(whole)} rows for a map of {first['points_in_map']} points"
        )
    whole.attrs.update(first)
    whole.attrs["chunk"] = [0, 1]
    for key in ("wall_s", "impedance_s", "fit_s", "stability_s", "fallbacks"):
        if key in first:
            whole.attrs[key] = type(first[key])(sum(t.attrs.get(key, 0) for t in order))
    return whole


# --- design answers ---------------------------------------------------------------------------
def _point_verdict(scene: Scene, K: float, B: float, knobs: dict[str, float], tolerance: float,
                   band_rad_s: tuple[float, float], n_points: int, weight: Weight,
                   model: str) -> dict[str, Any]:
    """One direct characterization of the display at ``knobs``: errors, stability, passivity."""
    import warnings

    from .characterize import fit_mbk
    from .exceptions import CharacterizationWarning, StabilityWarning
    from .theory import closed_loop_impedance
    from .theory.stability import max_pole_modulus

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StabilityWarning)
        warnings.simplefilter("ignore", CharacterizationWarning)
        point = atlas_scene(scene, K, B, knobs)
        omega = characterization_grid(band_rad_s, n_points)
        Z = closed_loop_impedance(point, omega, model)
        fit = fit_mbk(Z, omega, weight, band_rad_s)
    rho = float(max_pole_modulus(point)) if point.has("sampling") else float("nan")
    err_K = fit.K_N_per_m / K - 1.0
    err_B = fit.B_Ns_per_m / B - 1.0 if B > 0 else float("nan")
    within = abs(err_K) <= tolerance and (B == 0 or abs(err_B) <= tolerance)
    # No sampling effect, no exact poles: stability unknown (None), not held against the point.
    stable = bool(rho < 1.0) if np.isfinite(rho) else None
    passive = bool(np.all(Z.real >= 0))
    return {"knobs": dict(knobs), "K_fit_N_per_m": fit.K_N_per_m, "B_fit_Ns_per_m":
            fit.B_Ns_per_m, "M_fit_kg": fit.M_kg, "rel_stiffness_error": err_K,
            "rel_damping_error": err_B, "max_pole_modulus": rho, "stable": stable,
            "passive_in_band": passive, "solver": fit.solver,
            "ok": bool(within and stable is not False and passive)}


def _bisect(ok, good: float, bad: float, steps: int = 30, log: bool = True) -> float:
    """The edge between ``good`` (ok) and ``bad`` (not ok), bisected (in log when asked)."""
    for _ in range(steps):
        mid = np.sqrt(good * bad) if log and good > 0 and bad > 0 else 0.5 * (good + bad)
        if ok(mid):
            good = mid
        else:
            bad = mid
    return good


def design_limits(
    scene: Scene,
    stiffness_N_per_m: float,
    damping_Ns_per_m: float,
    *,
    tolerance: float = 0.1,
    band_rad_s: tuple[float, float] = (0.1, 1000.0),
    n_points: int = 400,
    weight: Weight = "linear",
    model: Literal["continuous", "hybrid"] = "continuous",
) -> dict[str, Any]:
    """Design limits that keep the characterized K and B within ``tolerance``, stable, passive.

    By bisection on the exact models (each step one characterization, the exact sampled-data
    poles and ``Re Z >= 0`` on the band), each knob varied alone from the scene's own value:
    the largest external delay (whole samples), the longest sample period (a whole divisor of
    the scene's delay when it has one) and the range of velocity-filter cut-offs. Every answer
    is checked by one direct characterization at the returned point (``check``).

    Parameters
    ----------
    scene : Scene
        The display (device and effects).
    stiffness_N_per_m, damping_Ns_per_m : float
        The virtual environment (K > 0).
    tolerance : float, optional
        Largest ``|K_fit / K - 1|`` and ``|B_fit / B - 1|`` (0.1 = 10 %).
    band_rad_s : (float, float), optional
        Characterization band in rad/s.
    n_points : int, optional
        Characterization grid size.
    weight : {"linear", "log", "per_decade"} or callable, optional
        ADE weight.
    model : {"continuous", "hybrid"}, optional
        Impedance model.

    Returns
    -------
    dict
        ``largest_delay_s``, ``longest_sample_period_s``, ``cutoff_range_rad_s`` (each
        ``None`` when even the scene's own value fails, or the knob is absent), the ``check``
        of each at its returned point, and ``at_scene`` (the scene's own verdict).

    """
    K, B = float(stiffness_N_per_m), float(damping_Ns_per_m)
    if not K > 0 or B < 0 or not 0 < tolerance < 1:
        raise CharacterizationError(
            f"design: K = {K} N/m, B = {B} N s/m, tolerance = {tolerance}: need K > 0, B >= 0 "
            "and a tolerance between 0 and 1 (e.g. 10%)"
        )
    args = (tolerance, band_rad_s, n_points, weight, model)
    T = float(scene.sample_period_s)
    delay0 = float(scene.delay_s)
    cutoff0 = float(scene.cutoff_rad_s) if scene.has("velocity_filter") else None

    def verdict(**knobs: float) -> dict[str, Any]:
        return _point_verdict(scene, K, B, knobs, *args)

    out: dict[str, Any] = {"K_N_per_m": K, "B_Ns_per_m": B, "tolerance": tolerance,
                           "band_rad_s": list(band_rad_s), "at_scene": verdict()}
    # Largest delay: whole samples, doubling then integer bisection.
    if scene.has("sampling"):
        def delay_ok(k: int) -> bool:
            return verdict(delay_s=k * T)["ok"]

        k0 = int(round(delay0 / T))
        if delay_ok(k0):
            good, bad = k0, max(1, 2 * k0)
            while delay_ok(bad) and bad < 10_000:
                good, bad = bad, 2 * bad
            while bad - good > 1:
                mid = (good + bad) // 2
                good, bad = (mid, bad) if delay_ok(mid) else (good, mid)
            out["largest_delay_s"] = good * T
            out["check_delay"] = verdict(delay_s=good * T)
        else:
            out["largest_delay_s"] = None
        # Longest sample period.
        if delay0 > 0:
            ks = [k for k in range(1, 200) if delay0 / k >= 1e-6]
            feasible = [delay0 / k for k in ks if verdict(sample_period_s=delay0 / k)["ok"]]
            out["longest_sample_period_s"] = max(feasible) if feasible else None
        else:
            def period_ok(t: float) -> bool:
                return verdict(sample_period_s=t)["ok"]

            if period_ok(T):
                bad = 2 * T
                good = T
                while period_ok(bad) and bad < 1.0:
                    good, bad = bad, 2 * bad
                out["longest_sample_period_s"] = _bisect(period_ok, good, bad)
            else:
                out["longest_sample_period_s"] = None
        if out["longest_sample_period_s"] is not None:
            out["check_sample_period"] = verdict(
                sample_period_s=out["longest_sample_period_s"])
    # Cut-off range: the feasible interval around the scene's own cut-off (or the best of a
    # log scan below Nyquist), its edges bisected.
    if cutoff0 is not None:
        def cut_ok(c: float) -> bool:
            return verdict(cutoff_rad_s=c)["ok"]

        nyquist = np.pi / T
        scan = np.geomspace(band_rad_s[0], 0.999 * nyquist, 24)
        flags = np.array([cut_ok(c) for c in scan])
        if flags.any():
            start = int(np.argmin(np.abs(np.log(scan / cutoff0))))
            if not flags[start]:
                start = int(np.flatnonzero(flags)[np.argmin(np.abs(
                    np.flatnonzero(flags) - start))])
            lo = start
            while lo > 0 and flags[lo - 1]:
                lo -= 1
            hi = start
            while hi < scan.size - 1 and flags[hi + 1]:
                hi += 1
            low = scan[lo] if lo == 0 else _bisect(cut_ok, scan[lo], scan[lo - 1])
            high = scan[hi] if hi == scan.size - 1 else _bisect(cut_ok, scan[hi], scan[hi + 1])
            out["cutoff_range_rad_s"] = [float(low), float(high)]
            out["check_cutoff"] = [verdict(cutoff_rad_s=low), verdict(cutoff_rad_s=high)]
        else:
            out["cutoff_range_rad_s"] = None
    return out


def format_design(answer: dict[str, Any]) -> str:
    """The design answer as a few console lines.

    Parameters
    ----------
    answer : dict
        The result of :func:`design_limits`.

    """
    tol = 100 * answer["tolerance"]
    lines = [f"K = {answer['K_N_per_m']:g} N/m, B = {answer['B_Ns_per_m']:g} N s/m, "
             f"characterized within {tol:g} %, stable and passive on "
             f"{answer['band_rad_s'][0]:g}-{answer['band_rad_s'][1]:g} rad/s:"]
    here = answer["at_scene"]
    lines.append(f"  at the scene's own settings: {'OK' if here['ok'] else 'NOT OK'} "
                 f"(K err {100 * here['rel_stiffness_error']:+.2f} %, B err "
                 f"{100 * here['rel_damping_error']:+.2f} %, |z|max "
                 f"{here['max_pole_modulus']:.4f})")

    def show(label: str, value: Any, check: Any, unit: str) -> None:
        if value is None:
            lines.append(f"  {label}: none (fails at the scene's own value)")
            return
        checks = check if isinstance(check, list) else [check]
        ok = all(c["ok"] for c in checks if c)
        lines.append(f"  {label}: {value} {unit} (checked by a direct fit: "
                     f"{'OK' if ok else 'FAILED'})")

    if "largest_delay_s" in answer:
        show("largest delay", answer["largest_delay_s"], answer.get("check_delay"), "s")
    if "longest_sample_period_s" in answer:
        value = answer["longest_sample_period_s"]
        show("longest sample period", None if value is None else f"{value:.6g}",
             answer.get("check_sample_period"), "s")
    if "cutoff_range_rad_s" in answer:
        value = answer["cutoff_range_rad_s"]
        show("velocity-filter cut-off range",
             None if value is None else f"{value[0]:.4g}-{value[1]:.4g}",
             answer.get("check_cutoff"), "rad/s")
    return "\n".join(lines)
