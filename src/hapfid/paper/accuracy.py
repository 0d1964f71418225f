"""What accuracy costs: the release's computed accuracy tables (no wall-clock numbers).

Two tables, both of computed errors only; what they cost in compute time is measured by
``benchmarks/estimate_cost.py`` and ``benchmarks/characterize_cost.py`` into
``results/benchmarks/`` (outside releases: timings differ between machines).

:func:`estimation_accuracy`
    Error of the estimated ES and ED against capture length, for each estimator, over
    independent runs (prefixes of each capture): ES pointwise (RMS relative error over the
    trusted frequencies in ``[w_min, w_s*/2]``) and ED as the low-band mean (the trusted
    frequencies up to ``low_fraction * w_s*``, Fig. 7's closing number), against what the
    estimate reads from a held-force capture, ``zoh(w) Z_held(w)`` (exact; within 0.5 % of the
    continuous-force impedance below 1000 rad/s at 1 kHz). Reported per (method, length):
    the mean error and the run-to-run sd, so a reader sees which length and estimator reach
    a given accuracy from one run.

:func:`characterization_accuracy`
    The MBK characterization (eq. 9) against grid points and solver tolerance: each fit's
    M, B, K and ADE relative to a reference fit on a finer grid at a tighter tolerance.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..capture.logs import read_capture
from ..characterize import characterize_scene
from ..estimate import EstimationError, estimate_impedance, shared_spectra, zoh_response
from ..scene import Scene
from ..theory import closed_loop_impedance, effective_impedances
from ..theory.closed_forms import stiffness_bandwidth

__all__ = ["characterization_accuracy", "estimation_accuracy"]


def estimation_accuracy(
    captures: Sequence[str | Path],
    scene: Scene,
    *,
    lengths_s: Sequence[float],
    methods: Sequence[str] = ("welch", "h1", "paper"),
    low_fraction: float = 0.2,
    **settings: Any,
) -> pd.DataFrame:
    """ES and ED errors of each estimator against capture length, over independent runs.

    Parameters
    ----------
    captures : sequence of path
        Independent runs of one condition (each at least ``max(lengths_s)`` long).
    scene : Scene
        The condition (its grid and band).
    lengths_s : sequence of float
        Capture lengths; each run is cut to its first ``length`` seconds.
    methods : sequence of str
        :func:`hapfid.estimate_impedance` methods (``"paper"`` with its 200-point window).
    low_fraction : float
        ED band: the trusted frequencies up to ``low_fraction * w_s*``.
    **settings
        Passed to :func:`hapfid.estimate_impedance` (``window_points`` for ``"h1"``).

    Returns
    -------
    DataFrame
        One row per (method, length_s): runs, ``ES_rms_err_pct`` (mean over runs) and its
        run sd, ``ED_err_pct`` (mean of the signed relative error of the low-band ED mean),
        ``ED_run_sd_pct``, ``ED_abs_err_pct`` (mean absolute) and ``trusted_fraction``; a
        length too short for a method gives a row with ``runs = 0``.
    """
    if not captures:
        raise ValueError(f"{scene.name}: no captures for the accuracy table")
    data = [read_capture(p).data for p in captures]
    T = scene.sample_period_s
    grid = scene.omega_grid()
    band = (scene.band["omega_min_rad_s"], scene.band["omega_max_rad_s"])
    truth = effective_impedances(
        closed_loop_impedance(scene, grid, "hybrid", human_force="held") * zoh_response(grid, T),
        grid,
    )
    ws = stiffness_bandwidth(scene)
    es_band = grid <= 0.5 * ws
    ed_band = grid <= low_fraction * ws
    options = {method: dict(settings, window_points=200) if method == "paper" else settings
               for method in methods}
    # (ES error, ED error, trusted fraction) per (method, length), over the runs that give one;
    # the methods of one run and length share its transforms (bit for bit the same numbers)
    metrics: dict[tuple[str, float], list[tuple[float, float, float]]] = {
        (method, length): [] for method in methods for length in lengths_s}
    for length in lengths_s:
        n = int(round(length / T))
        for frame in data:
            if len(frame) < n:
                raise ValueError(
                    f"{scene.name}: a capture has {len(frame) * T:g} s, shorter than the "
                    f"{length:g} s asked for; shorten accuracy.lengths_s"
                )
            head = frame.iloc[:n]
            with shared_spectra():
                for method in methods:
                    try:
                        r = estimate_impedance(head, method=method, omega=grid, band_rad_s=band,
                                               **options[method])
                    except EstimationError:
                        continue
                    eff = r.effective()
                    use_es, use_ed = r.trusted & es_band, r.trusted & ed_band
                    if not (use_es.any() and use_ed.any()):
                        continue
                    rel = eff.ES[use_es] / truth.ES[use_es] - 1.0
                    metrics[method, length].append((
                        100 * float(np.sqrt(np.mean(rel**2))),
                        100 * float(eff.ED[use_ed].mean() / truth.ED[use_ed].mean() - 1),
                        float(r.trusted.mean()),
                    ))
    rows = []
    for (method, length), values in metrics.items():
        es_err, ed_err, trusted = ([v[i] for v in values] for i in range(3))
        k = len(values)
        rows.append(
            {
                "method": method, "length_s": float(length), "runs": k,
                "ES_rms_err_pct": float(np.mean(es_err)) if k else math.nan,
                "ES_run_sd_pct": float(np.std(es_err, ddof=1)) if k > 1 else math.nan,
                "ED_err_pct": float(np.mean(ed_err)) if k else math.nan,
                "ED_run_sd_pct": float(np.std(ed_err, ddof=1)) if k > 1 else math.nan,
                "ED_abs_err_pct": float(np.mean(np.abs(ed_err))) if k else math.nan,
                "trusted_fraction": float(np.mean(trusted)) if k else math.nan,
            }
        )
    return pd.DataFrame(rows)


def characterization_accuracy(
    scene: Scene,
    band: tuple[float, float],
    *,
    weights: Sequence[str] = ("linear", "log"),
    n_points: Sequence[int] = (100, 300, 1000, 2000, 4000),
    tols: Sequence[float] = (1e-6, 1e-8, 1e-10),
    reference_n_points: int = 16000,
    reference_tol: float = 1e-12,
    spacing: str = "log",
    rule: str = "trapezoid",
) -> pd.DataFrame:
    """M, B, K and ADE of the characterization against grid points and solver tolerance.

    Parameters
    ----------
    scene : Scene
        The display characterized (continuous model).
    band : (float, float)
        Characterization band in rad/s.
    weights : sequence of str
        Weighting functions (:func:`hapfid.characterize.weight_values`).
    n_points, tols : sequence
        Grid sizes and solver tolerances compared.
    reference_n_points, reference_tol : int, float
        The reference fit every other is compared with.
    spacing, rule : str
        Grid spacing and integration rule (as the workflow's ``characterize`` settings).

    Returns
    -------
    DataFrame
        One row per (weight, n_points, tol): the fit and its relative differences (%) from
        the reference, and the largest of those.
    """
    rows = []
    for weight in weights:
        # The cvxpy fit throughout: this table measures its tolerance (decision 0073).
        ref = characterize_scene(scene, band, reference_n_points, weight, spacing=spacing,
                                 rule=rule, tol=reference_tol, method="cvxpy")
        for n in n_points:
            for tol in tols:
                fit = characterize_scene(scene, band, n, weight, spacing=spacing, rule=rule,
                                         tol=tol, method="cvxpy")
                row = {"weight": weight, "n_points": int(n), "tol": float(tol)}
                worst = 0.0
                for name in ("M_kg", "B_Ns_per_m", "K_N_per_m", "ade"):
                    value, reference = getattr(fit, name), getattr(ref, name)
                    diff = 100 * (value - reference) / abs(reference) if reference else math.nan
                    row[name] = float(value)
                    row[f"{name}_vs_reference_pct"] = float(diff)
                    worst = max(worst, abs(diff)) if math.isfinite(diff) else worst
                row["max_abs_vs_reference_pct"] = worst
                row["reference_n_points"] = int(reference_n_points)
                row["reference_tol"] = float(reference_tol)
                rows.append(row)
    return pd.DataFrame(rows)
