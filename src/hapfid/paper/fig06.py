"""Fig. 6: a spring-damper display against three mass-damper-spring models, ADE per band.

The models (paper section 5.4): damping and stiffness without mass (``"BK"``), mass and
damping without stiffness (``"MB"``), and the optimal one of eq. 9 (``"MBK"``). The paper
does not say how the two restricted models were chosen. We take the optimal model with the
missing term removed: that is the reading its text describes ("at low frequencies the models
with damping and stiffness have similar dynamics" to the display). The other reading -- the
best model of each restricted form, re-fitted by eq. 9 -- is measured too and reported in the
table (rows ``BK refit``, ``MB refit``): with the linear weight over 0.1-1000 rad/s the
re-fitted damper-spring has K of a few N/m and an ADE near 1 even in the low band, which
contradicts the paper's description.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ..characterize import DEFAULT_TOL, MBKFit, ade, characterization_grid, fit_mbk
from ..plots.bode import Curve, Mark, bode_effective_figure
from ..plots.labels import column_header, format_number, format_quantity, lay_out
from ..scene import Scene
from ..theory import closed_loop_impedance, effective_impedances, impedance_function
from .table1 import range_columns

__all__ = ["MODELS", "fig06_figure", "fig06_models"]

#: Model -> (legend label, terms kept from the optimal model, re-fitted by eq. 9).
MODELS: dict[str, tuple[str, str, bool]] = {
    "BK": ("damping + stiffness (no mass)", "BK", False),
    "MB": ("mass + damping (no stiffness)", "MB", False),
    "MBK": ("optimal mass + damping + stiffness", "MBK", False),
    "BK refit": ("best damping + stiffness (eq. 9 with M = 0)", "BK", True),
    "MB refit": ("best mass + damping (eq. 9 with K = 0)", "MB", True),
}
_DRAWN = ("BK", "MB", "MBK")


def fig06_models(
    scene: Scene,
    bands: Mapping[str, Sequence[float]],
    settings: Mapping[str, Any],
    weight: str = "linear",
) -> tuple[dict[str, MBKFit], pd.DataFrame]:
    """Fit the three models over the widest band and tabulate their ADE on every band.

    Parameters
    ----------
    scene : Scene
        The display.
    bands : mapping
        Band name -> (w1, w2) in rad/s; the fit uses the band spanning all of them.
    settings : mapping
        The ``characterize`` settings: ``n_points``, optional ``model``, ``rule``, ``tol``,
        ``method`` (default ``"auto"``).
    weight : str
        Weight of the fits and ADEs.

    Returns
    -------
    (dict, DataFrame)
        The fits by terms, and one row per model (``model`` its terms): its M, B, K, its
        ADE on each band and, for the fitted models (``MBK`` and the refits), each
        parameter's range within the fit's tolerance (``M_min_g`` ... ``K_max_N_per_m``,
        ``range_ade_tol``; NaN for the models with a term removed, which are not fits).
    """
    edges = sorted({float(v) for band in bands.values() for v in band})
    full = (edges[0], edges[-1])
    omega = characterization_grid(
        full, settings["n_points"], settings.get("spacing", "log"), breakpoints=edges
    )
    Z = _impedance(scene, omega, settings)
    rule, tol = settings.get("rule", "trapezoid"), settings.get("tol", DEFAULT_TOL)
    method = settings.get("method", "auto")  # decision 0073
    optimal = fit_mbk(Z, omega, weight, full, rule, tol=tol, method=method, ranges=True)
    fits, rows = {}, []
    for name, (label, terms, refit) in MODELS.items():
        fit = (
            fit_mbk(Z, omega, weight, full, rule, terms=terms, tol=tol, method=method,
                    ranges=True) if refit
            else optimal if terms == "MBK" else _keep_terms(optimal, terms)
        )
        fits[name] = fit
        row = {"model": name, "description": label, "M_g": 1e3 * fit.M_kg,
               "B_Ns_per_m": fit.B_Ns_per_m, "K_N_per_m": fit.K_N_per_m}
        for band_name, band in bands.items():
            row[f"ADE {band_name} {band[0]:g}-{band[1]:g} rad/s"] = ade(
                fit.impedance(omega), Z, omega, weight, tuple(band), rule
            )
        rows.append({**row, **range_columns(fit)})
    return fits, pd.DataFrame(rows)


def _keep_terms(fit: MBKFit, terms: str) -> MBKFit:
    # The optimal model with the other terms set to zero; its ADE is re-evaluated by the caller.
    M, B, K = (v if t in terms else 0.0 for v, t in zip(fit.params, "MBK", strict=True))
    return replace(fit, M_kg=M, B_Ns_per_m=B, K_N_per_m=K, terms=terms, ade=float("nan"),
                   ranges=(), range_tol=float("nan"))


def fig06_figure(
    scene: Scene, fits: Mapping[str, MBKFit], table: pd.DataFrame, settings: Mapping[str, Any]
) -> plt.Figure:
    """Bode and effective impedances of the display and the models, with the ADE table.

    Parameters
    ----------
    scene : Scene
        The display.
    fits : mapping
        :func:`fig06_models` fits.
    table : DataFrame
        :func:`fig06_models` table.
    settings : mapping
        ``n_points`` and optional ``model``.

    Returns
    -------
    matplotlib.figure.Figure
    """
    band = fits["MBK"].band
    omega = np.geomspace(*band, settings["n_points"])
    Z = _impedance(scene, omega, settings)
    kwargs = {"human_force": "held"} if settings.get("model") == "hybrid" else {}
    evaluate = impedance_function(scene, settings.get("model", "continuous"), **kwargs)
    curves = [Curve("display (eq. 6)", Z,
                    effective_impedances(Z, omega, evaluate=evaluate), color="black")]
    for name, ls in zip(_DRAWN, ("--", "-.", ":"), strict=True):
        Zm = fits[name].impedance(omega)
        curves.append(Curve(f"{name} model", Zm, effective_impedances(Zm, omega), linestyle=ls))
    bands = [c for c in table.columns if c.startswith("ADE ")]
    marks = sorted({float(v) for c in bands for v in c.split()[2].split("-")})
    q = format_quantity
    fig = bode_effective_figure(
        curves, [Mark(w, f"band edge {q(w, 'rad/s')}", kind="band edge") for w in marks[1:-1]],
        title=(f"Fig. 6 ({scene.name}): K = {q(scene.K, 'N/m')}, B = {q(scene.B, 'N s/m')}, "
               f"w0 = {q(scene.cutoff_rad_s, 'rad/s')}, t_d = {q(scene.delay_s, 's')}\n"
               f"m = {q(scene.m, 'kg')}, b = {q(scene.b, 'N s/m')}, "
               f"T = {q(scene.sample_period_s, 's')}"),
    )
    fig.set_figheight(fig.get_figheight() + 1.3)
    # The curves' key (with its footnote) at the very bottom, the ADE table above it, the
    # panels above both: measured, so that none covers another.
    old = fig.legends[0]
    handles, names = old.legend_handles, [t.get_text() for t in old.get_texts()]
    title, ncol = old.get_title().get_text(), old._ncols
    old.remove()
    key = fig.legend(handles, names, loc="lower center", bbox_to_anchor=(0.5, 0.0),
                     ncol=ncol, frameon=False, title=title, title_fontsize=6)
    lay_out(fig)
    key_height = key.get_window_extent().height / fig.bbox.height
    table_height = 0.14
    bottom = key_height + table_height + 0.04
    fig.get_layout_engine().set(rect=(0, bottom, 1, 1 - bottom))
    ax = fig.add_axes((0.05, key_height + 0.005, 0.9, table_height))
    ax.axis("off")
    shown = table[table["model"].isin(_DRAWN)]
    columns = ["M_g", "B_Ns_per_m", "K_N_per_m", *bands]
    cells = [[format_number(v, 4) for v in shown.loc[i, columns]] for i in shown.index]
    grid = ax.table(cellText=cells, rowLabels=list(shown["model"]),
                    colLabels=[column_header(c) for c in columns[:3]]
                    + [c.removeprefix("ADE ").replace("-", "–") for c in bands],
                    loc="center", cellLoc="center")
    grid.auto_set_font_size(False)
    grid.set_fontsize(6)
    weight = fits["MBK"].weight
    ax.set_title(f"models and their average distortion error (eq. 8, {weight} weight) per band",
                 fontsize=7)
    return fig


def _impedance(scene: Scene, omega: np.ndarray, settings: Mapping[str, Any]) -> np.ndarray:
    model = settings.get("model", "continuous")
    kwargs = {"human_force": "held"} if model == "hybrid" else {}
    return closed_loop_impedance(scene, omega, model, **kwargs)
