"""Table 1 of the paper: the optimal mass-damper-spring model for two weighting functions.

The paper reports M = 249 g, B = 2.79 N s/m, K = 1053 N/m (linear weight) and 249 g, 2.85,
1058 (logarithmic weight) for "a closed-loop spring-damper rendering" (eq. 6) it does not
specify. This module computes the table for a scene and the analyses that found and test the
scene (``config/scenes/table1_spring_damper.yaml``):

* :func:`match_linear_row` solves for the device mass and the virtual damping and stiffness
  that reproduce the linear row exactly, given the scene's other parameters (its effects);
* :func:`family_search` repeats that for a grid of cut-offs and external delays and records
  the log-weight row each family then predicts -- the search and its sensitivity in one table;
* :func:`sensitivity` gives the elasticities ``d ln(fit) / d ln(parameter)`` of the fitted
  M, B, K with respect to every scene parameter;
* :func:`weight_readings` fits the scene under every reading of ``W = log(w)`` considered
  (clipped, absolute, shifted, base 10, and the per-decade measure), to show which way each
  moves the fit.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from scipy.optimize import least_squares

from ..characterize import MBKFit, Weight
from ..scene import Scene
from .settings import characterize_with

__all__ = [
    "PAPER_TABLE1",
    "READINGS",
    "TABLE1_ROWS",
    "family_search",
    "match_linear_row",
    "range_columns",
    "sensitivity",
    "table1",
    "weight_readings",
]

#: The paper's Table 1, in SI units: weight -> (M kg, B N s/m, K N/m).
PAPER_TABLE1: dict[str, tuple[float, float, float]] = {
    "linear": (0.249, 2.79, 1053.0),
    "log": (0.249, 2.85, 1058.0),
}

#: Rows of our Table 1: (weight, paper row compared against). ``per_decade`` is the reading
#: of the paper's log weight as a logarithmic integration measure (``W dw = d ln w``, e.g. a
#: sum over log-spaced frequencies): the one under which the Table 1 scene matches both rows.
TABLE1_ROWS: tuple[tuple[str, str], ...] = (
    ("linear", "linear"), ("log", "log"), ("per_decade", "log"),
)

#: Readings of the paper's "logarithmic, W = log(w)" weight (all non-negative, so convex).
READINGS: dict[str, Weight] = {
    "log: max(ln w, 0) [default]": "log",
    "log: |ln w|": lambda w: np.abs(np.log(w)),
    "log: ln(w / w1)": lambda w: np.log(w / w[0]),
    "log: log10(w) + 1": lambda w: np.log10(w) + 1.0,
    "per-decade: 1 / w": "per_decade",
    "per-decade x log: max(ln w, 0) / w": lambda w: np.maximum(np.log(w), 0.0) / w,
}

_FREE_FIELDS = ("device.mass_kg", "environment.damping_Ns_per_m", "environment.stiffness_N_per_m")


def _fit(scene: Scene, settings: Mapping[str, Any], weight: Weight, *,
         ranges: bool = False) -> MBKFit:
    return characterize_with(scene, tuple(settings["band_rad_s"]), weight, settings,
                             ranges=ranges)


def range_columns(fit: MBKFit, mass_unit: str = "g") -> dict[str, float]:
    """The fit's parameter ranges within its tolerance as table columns (decision 0160).

    ``M_min_g`` ... ``K_max_N_per_m`` and ``range_ade_tol``: for each parameter the interval of
    values whose best model (the others refitted) has an ADE within ``range_ade_tol`` of the
    fit's; NaN where the fit has none (:func:`hapfid.characterize.ranges.parameter_ranges`).

    Parameters
    ----------
    fit : MBKFit
        A fit with ``ranges`` (``fit_mbk(..., ranges=True)``), or without (NaN columns).
    mass_unit : {"g"}
        Unit of the mass columns.

    Returns
    -------
    dict
    """
    nan = float("nan")
    ranges = fit.ranges or ((nan, nan),) * 3
    out: dict[str, float] = {}
    for (lo, hi), name, factor in zip(ranges, (f"M_{{}}_{mass_unit}", "B_{}_Ns_per_m",
                                               "K_{}_N_per_m"), (1e3, 1.0, 1.0), strict=True):
        out[name.format("min")], out[name.format("max")] = factor * lo, factor * hi
    out["range_ade_tol"] = fit.range_tol
    return out


def table1(scene: Scene, settings: Mapping[str, Any]) -> pd.DataFrame:
    """Table 1 for ``scene``: the optimal M, B, K per weight, beside the paper's values.

    Rows: the linear weight, the log weight ``max(ln w, 0)`` and the per-decade reading of
    the log weight (:data:`TABLE1_ROWS`), the last two both against the paper's log row.

    Parameters
    ----------
    scene : Scene
        The spring-damper display.
    settings : mapping
        ``band_rad_s`` (w1, w2) and the ``characterize`` settings (``n_points``, optional
        ``spacing``, ``rule``, ``model``, ``tol``; see
        :func:`hapfid.paper.settings.characterize_with`).

    Returns
    -------
    DataFrame
        One row per weight: the fit, its ADE and solver, the paper's values and the relative
        differences, and each parameter's range within the fit's tolerance (``M_min_g`` ...
        ``K_max_N_per_m``, ``range_ade_tol``; :func:`range_columns`).
    """
    rows = []
    for weight, paper_row in TABLE1_ROWS:
        paper = PAPER_TABLE1[paper_row]
        fit = _fit(scene, settings, weight, ranges=True)
        rows.append({
            "weight": weight, "M_g": 1e3 * fit.M_kg, "B_Ns_per_m": fit.B_Ns_per_m,
            "K_N_per_m": fit.K_N_per_m, "ade": fit.ade,
            "paper_M_g": 1e3 * paper[0], "paper_B_Ns_per_m": paper[1],
            "paper_K_N_per_m": paper[2],
            **dict(zip(("rel_diff_M", "rel_diff_B", "rel_diff_K"), _rel(fit.params, paper),
                       strict=True)),
            "solver": fit.solver, "status": fit.status, **range_columns(fit),
        })
    return pd.DataFrame(rows)


def match_linear_row(
    scene: Scene,
    settings: Mapping[str, Any],
    target: Sequence[float] = PAPER_TABLE1["linear"],
    weight: Weight = "linear",
) -> tuple[Scene, float]:
    """Solve for m, B and K of ``scene`` so that its optimal MBK model equals ``target``.

    The other parameters (device damping, sample period, cut-off, delay) stay as given. The
    three fitted values depend smoothly and almost one-to-one on (m, B, K), so a bounded
    least-squares solve from ``(M, B + K tau, K)`` converges in a few steps.

    Parameters
    ----------
    scene : Scene
        Spring-damper scene giving the effects and the device damping.
    settings : mapping
        As in :func:`table1`.
    target : (M, B, K)
        The row to reproduce (kg, N s/m, N/m).
    weight : {"linear", "log"} or callable
        Weight of that row.

    Returns
    -------
    (Scene, float)
        The matched scene and the largest remaining relative difference.
    """
    tgt = np.asarray(target, dtype=float)

    def with_x(x: np.ndarray) -> Scene:
        return scene.with_values(dict(zip(_FREE_FIELDS, map(float, x), strict=True)))

    def residual(x: np.ndarray) -> np.ndarray:
        return _rel(_fit(with_x(x), settings, weight).params, tgt)

    tau = scene.total_delay_s
    x0 = np.array([tgt[0], max(tgt[1] + tgt[2] * tau - scene.b, 1e-3), tgt[2]])
    sol = least_squares(
        residual, x0, bounds=([1e-4, 0.0, 0.0], [np.inf, np.inf, np.inf]),
        x_scale=np.abs(x0) * 1e-2, diff_step=1e-6, xtol=1e-12, ftol=1e-12,
    )
    return with_x(sol.x), float(np.max(np.abs(sol.fun)))


def family_search(
    base: Scene,
    settings: Mapping[str, Any],
    cutoffs_rad_s: Sequence[float],
    delays_s: Sequence[float],
    readings: Mapping[str, Weight] | None = None,
) -> pd.DataFrame:
    """Match the linear row for every (cut-off, delay) family and record its log rows.

    Parameters
    ----------
    base : Scene
        Spring-damper scene with the ``velocity_filter`` and ``delay`` effects.
    settings : mapping
        As in :func:`table1`.
    cutoffs_rad_s, delays_s : sequence of float
        The families: velocity-filter cut-off and external delay.
    readings : mapping, optional
        Name -> weight of the log rows to record (default: the package ``"log"`` weight).

    Returns
    -------
    DataFrame
        One row per family: the matched m, B, K, the stability margin ``b + B - K tau``, the
        linear-row residual and, per reading, the fitted M, B, K and their differences from
        the paper's log row.
    """
    readings = readings or {"log": "log"}
    paper_log = PAPER_TABLE1["log"]
    rows = []
    for w0 in cutoffs_rad_s:
        for td in delays_s:
            family = base.with_values({
                "effects.velocity_filter.cutoff_rad_s": float(w0), "effects.delay.delay_s": td,
            })
            matched, residual = match_linear_row(family, settings)
            row = {
                "cutoff_rad_s": float(w0), "delay_s": float(td), "m_kg": matched.m,
                "B_Ns_per_m": matched.B, "K_N_per_m": matched.K,
                "margin_Ns_per_m": matched.b + matched.B - matched.K * matched.total_delay_s,
                "linear_row_max_rel_diff": residual,
            }
            for name, weight in readings.items():
                fit = _fit(matched, settings, weight)
                rel = _rel(fit.params, paper_log)
                row.update({
                    f"{name}: M_g": 1e3 * fit.M_kg, f"{name}: B_Ns_per_m": fit.B_Ns_per_m,
                    f"{name}: K_N_per_m": fit.K_N_per_m,
                    f"{name}: max_rel_diff_to_paper_log": float(np.max(np.abs(rel))),
                })
            rows.append(row)
    return pd.DataFrame(rows)


_PARAMETERS: dict[str, Callable[[Scene], float]] = {
    "device.mass_kg": lambda s: s.m,
    "device.damping_Ns_per_m": lambda s: s.b,
    "environment.stiffness_N_per_m": lambda s: s.K,
    "environment.damping_Ns_per_m": lambda s: s.B,
    "effects.velocity_filter.cutoff_rad_s": lambda s: s.cutoff_rad_s,
    "render.sample_period_s": lambda s: s.sample_period_s,
}


def sensitivity(
    scene: Scene, settings: Mapping[str, Any], rel_step: float = 1e-3
) -> pd.DataFrame:
    """Elasticities ``d ln(fit) / d ln(parameter)`` of the optimal M, B, K (central differences).

    An elasticity of 1 means a 1 % change of the parameter moves the fitted value by 1 %.
    The sample period is varied with the external delay held at its number of samples. The
    external delay itself is varied by one sample (it may be zero): its row gives the
    relative change of the fit per +1 ms.

    Parameters
    ----------
    scene : Scene
        The Table 1 scene.
    settings : mapping
        As in :func:`table1`.
    rel_step : float
        Relative step of the central differences.

    Returns
    -------
    DataFrame
        One row per (weight, parameter).
    """
    fields = dict(_PARAMETERS)
    rows = []
    for weight in PAPER_TABLE1:
        base = np.asarray(_fit(scene, settings, weight).params)
        for field, get in fields.items():
            value = get(scene)
            up, down = (
                _fit(_scaled(scene, field, value, 1 + sign * rel_step), settings, weight).params
                for sign in (1, -1)
            )
            elasticity = (np.asarray(up) - np.asarray(down)) / (2 * rel_step * base)
            rows.append({"weight": weight, "parameter": field, "value": value,
                         **dict(zip(("M", "B", "K"), elasticity, strict=True))})
        delay_step = 1e-3  # one sample of T = 1 ms keeps the sampled scene valid
        td = scene.delay_s
        up = _fit(scene.with_values({"effects.delay.delay_s": td + delay_step}), settings,
                  weight).params
        per_ms = (np.asarray(up) - base) / base
        rows.append({"weight": weight, "parameter": "effects.delay.delay_s (+1 ms)",
                     "value": td, **dict(zip(("M", "B", "K"), per_ms, strict=True))})
    return pd.DataFrame(rows)


def _scaled(scene: Scene, field: str, value: float, factor: float) -> Scene:
    updates = {field: value * factor}
    if field == "render.sample_period_s" and scene.delay_s:
        # A sampled delay is a whole number of samples: keep k = t_d / T as T changes.
        updates["effects.delay.delay_s"] = scene.delay_s * factor
    return scene.with_values(updates)


def weight_readings(
    scene: Scene, settings: Mapping[str, Any], readings: Mapping[str, Weight] | None = None
) -> pd.DataFrame:
    """The optimal model under each reading of the paper's log weight, against the linear row.

    Parameters
    ----------
    scene : Scene
        The Table 1 scene.
    settings : mapping
        As in :func:`table1`.
    readings : mapping, optional
        Name -> weight; default :data:`READINGS`.

    Returns
    -------
    DataFrame
        One row per reading: M, B, K, their change from the linear-weight fit, and the
        paper's change (log row minus linear row).
    """
    readings = readings or READINGS
    linear = np.asarray(_fit(scene, settings, "linear").params)
    paper = np.subtract(PAPER_TABLE1["log"], PAPER_TABLE1["linear"])
    rows = []
    for name, weight in readings.items():
        fit = np.asarray(_fit(scene, settings, weight).params)
        delta = fit - linear
        rows.append({
            "reading": name, "M_g": 1e3 * fit[0], "B_Ns_per_m": fit[1], "K_N_per_m": fit[2],
            "dM_g": 1e3 * delta[0], "dB_Ns_per_m": delta[1], "dK_N_per_m": delta[2],
            "paper_dM_g": 1e3 * paper[0], "paper_dB_Ns_per_m": paper[1],
            "paper_dK_N_per_m": paper[2],
            "signs_match_paper": bool(np.sign(delta[1]) == np.sign(paper[1])
                                      and np.sign(delta[2]) == np.sign(paper[2])),
        })
    return pd.DataFrame(rows)


def _rel(values: Sequence[float], reference: Sequence[float]) -> np.ndarray:
    ref = np.asarray(reference, dtype=float)
    return (np.asarray(values, dtype=float) - ref) / ref
