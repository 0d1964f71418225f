"""Your own display, end to end: theory, characterization, margin and estimate of any scene.

The front door for a lab's display (``docs/your-own-display.md``). Every function takes a
:class:`~hapfid.scene.Scene` (``hapfid.load_scene(path)`` of a file anywhere) and either
returns results or writes them under an output directory, by default
``results/displays/{scene}/`` (:func:`display_dir`) -- outside every release of the paper:

* :func:`write_theory` -- the Bode and effective-impedance figure (PDF, PNG, provenance);
* :func:`characterize_display` / :func:`write_characterization` -- the optimal MBK model
  and its ADE over the scene's band (CSV and JSON), per variant;
* :func:`margin_summary` / :func:`write_margin` -- exact sampled-data stability, the
  continuous oracle, passivity and the margins (:mod:`hapfid.theory.stability`);
* :func:`estimate_display` / :func:`write_estimates` -- impedance estimate, time-domain
  identification and the measured-vs-theory figure and table from captures of the scene.

``hapfid theory|characterize|margin|estimate`` and the workflow's ``displays`` rules call
exactly these functions.

Examples
--------
>>> import hapfid
>>> scene = hapfid.Scene.from_dict({"name": "lab", "device": {"mass_kg": 0.15,
...     "damping_Ns_per_m": 0.2}, "environment": {"type": "spring", "stiffness_N_per_m": 300},
...     "render": {"sample_period_s": 0.0005}, "effects": {"sampling": {}}})
>>> hapfid.display.margin_summary(scene, margins=False)["stable"]
True
>>> fits = hapfid.display.characterize_display(scene, n_points=200)
>>> round(float(fits.loc[0, "K_N_per_m"]))
300
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from .scene import Scene

__all__ = [
    "DEFAULT_ESTIMATE",
    "DISPLAYS_DIR",
    "characterize_display",
    "display_dir",
    "estimate_display",
    "group_captures",
    "margin_summary",
    "stability_warnings",
    "write_characterization",
    "write_estimates",
    "write_margin",
    "write_theory",
]

#: Default root of a display's outputs (never inside a release of the paper).
DISPLAYS_DIR = "results/displays"
#: Frequency-domain estimate settings used when none are given: none, i.e. the defaults of
#: :func:`hapfid.estimate_impedance` (the workflow passes its ``estimate.frequency``).
DEFAULT_ESTIMATE: dict[str, Any] = {}


def display_dir(scene: Scene, out: str | Path | None = None) -> Path:
    """The output directory of a display: ``out`` if given, else ``results/displays/{name}``.

    Parameters
    ----------
    scene : Scene
        The display.
    out : path, optional
        An explicit directory (``-o DIR`` of the CLI).

    Returns
    -------
    Path

    """
    return Path(out) if out is not None else Path(DISPLAYS_DIR, scene.name)


def _progress(items: Sequence[Any], desc: str, enabled: bool) -> Iterable[Any]:
    if not enabled or len(items) < 2:
        return items
    from tqdm import tqdm

    return tqdm(items, desc=desc, unit="item", leave=False)


def _record(rule: str, scene: Scene, inputs: Mapping[str, Any] | None, params: Mapping[str, Any]):
    from .provenance import provenance_record

    files = dict(inputs or {})
    if Path(scene.source).is_file() and "scene" not in files:
        files["scene"] = scene.source
    return provenance_record(rule=rule, inputs=files, params=dict(params),
                             extra={"scene_name": scene.name, "scene_sha256": scene.sha256()})


# --- theory ------------------------------------------------------------------------------------
def write_theory(
    scene: Scene,
    out_dir: str | Path | None = None,
    *,
    models: Sequence[str] = ("continuous",),
    n_points: int = 2000,
    marks: Sequence[str] | None = None,
    rule: str = "hapfid theory",
) -> list[Path]:
    """Write the scene's Bode + effective-impedance figure: ``theory.pdf``, ``.png``, sidecar.

    Parameters
    ----------
    scene : Scene
        Its variants are drawn as the paper's figures draw them (one colour each).
    out_dir : path, optional
        Output directory (default :func:`display_dir`).
    models : sequence of {"continuous", "hybrid"}
        Impedance models drawn (``("continuous", "hybrid")`` draws both, as Fig. 10).
    n_points : int
        Points of the log-spaced grid over the scene's band.
    marks : sequence of str, optional
        Frequencies marked (:data:`hapfid.plots.theory.MARKS`; default chosen from the scene).
    rule : str
        What made the figure, for its provenance.

    Returns
    -------
    list of Path
        The files written.

    """
    from .plots.display import bode_effective
    from .plots.style import save_figure

    out = display_dir(scene, out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig = bode_effective(scene, models=models, marks=marks, n_points=n_points)
    record = _record(rule, scene, None, {"models": list(models), "n_points": n_points,
                                         "marks": None if marks is None else list(marks)})
    import matplotlib.pyplot as plt

    try:
        return save_figure(fig, out / "theory", record)
    finally:
        plt.close(fig)


# --- characterization ---------------------------------------------------------------------------
def characterize_display(
    scene: Scene,
    *,
    weight: str = "per_decade",
    band_rad_s: tuple[float, float] | None = None,
    n_points: int = 2000,
    model: str = "continuous",
    progress: bool = False,
):
    """Optimal MBK model and ADE of every variant over the scene's band (paper eq. 9-11).

    Parameters
    ----------
    scene : Scene
        The display (each variant is one row).
    weight : {"per_decade", "linear", "log"}
        Weighting function ``W(w)`` of the ADE (see :func:`hapfid.characterize.weight_values`);
        the default weighs every decade alike, the reading that reproduces Table 1's log row.
    band_rad_s : (float, float), optional
        Characterization band (default the scene's ``band``).
    n_points : int
        Log-spaced grid points.
    model : {"continuous", "hybrid"}
        Impedance model characterized (hybrid: the held-force ZOH model).
    progress : bool
        Show a progress bar over the variants.

    Returns
    -------
    pandas.DataFrame
        One row per variant: ``scene``, ``label``, ``M_kg``, ``B_Ns_per_m``, ``K_N_per_m``,
        ``ade``, the settings and ``warnings`` (why the fit may mislead, ``""`` if nothing).

    """
    import pandas as pd

    from .characterize.mbk import characterize_scene, fit_warnings
    from .characterize.quadrature import characterization_grid
    from .theory import closed_loop_impedance

    band = tuple(band_rad_s) if band_rad_s is not None else (
        scene.band["omega_min_rad_s"], scene.band["omega_max_rad_s"])
    rows = []
    variants = list(scene.variants())
    for label, variant in _progress(variants, "characterize", progress):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", category=_characterization_warning())
            fit = characterize_scene(variant, band, n_points, weight, model=model)
        omega = characterization_grid(band, n_points, "log")
        kwargs = {"human_force": "held"} if model == "hybrid" else {}
        Z = closed_loop_impedance(variant, omega, model, **kwargs)
        notes = fit_warnings(fit, Z, omega, weight)
        for note in notes:
            warnings.warn(f"{variant.name}: MBK fit: {note}", _characterization_warning(),
                          stacklevel=2)
        rows.append({
            "scene": variant.name, "label": label, "M_kg": fit.M_kg,
            "B_Ns_per_m": fit.B_Ns_per_m, "K_N_per_m": fit.K_N_per_m, "ade": fit.ade,
            "weight": fit.weight, "band_min_rad_s": band[0], "band_max_rad_s": band[1],
            "n_points": n_points, "model": model, "solver": fit.solver,
            "warnings": " | ".join(notes),
        })
    return pd.DataFrame(rows)


def _characterization_warning() -> type[Warning]:
    from .exceptions import CharacterizationWarning

    return CharacterizationWarning


def write_characterization(
    scene: Scene, out_dir: str | Path | None = None, *, rule: str = "hapfid characterize",
    **settings: Any,
) -> list[Path]:
    """Write :func:`characterize_display` as ``characterization.csv`` and ``.json``.

    Parameters
    ----------
    scene : Scene
        The display.
    out_dir : path, optional
        Output directory (default :func:`display_dir`).
    rule : str
        What made the files, for their provenance.
    **settings
        Passed to :func:`characterize_display` (``weight``, ``band_rad_s``, ``n_points``,
        ``model``, ``progress``).

    Returns
    -------
    list of Path

    """
    from .provenance import write_sidecar

    out = display_dir(scene, out_dir)
    out.mkdir(parents=True, exist_ok=True)
    table = characterize_display(scene, **settings)
    csv, js = out / "characterization.csv", out / "characterization.json"
    table.to_csv(csv, index=False, float_format="%.10g", lineterminator="\n")
    shown = {k: v for k, v in settings.items() if k != "progress"}
    record = _record(rule, scene, None, shown)
    js.write_text(json.dumps({"scene": scene.name, "settings": shown,
                              "rows": table.to_dict(orient="records")}, indent=2) + "\n")
    return [csv, js, write_sidecar(csv, record, [csv, js])]


# --- margin -----------------------------------------------------------------------------------
def margin_summary(scene: Scene, *, margins: bool = True) -> dict[str, Any]:
    """Stability, passivity and margins of every variant, as one JSON-ready mapping.

    Parameters
    ----------
    scene : Scene
        The display.
    margins : bool
        Also search the largest delay, longest sample period and lowest cut-off.

    Returns
    -------
    dict
        A scene without variants: the fields of
        :meth:`hapfid.theory.stability.StabilityReport.to_dict`. With variants: ``scene``,
        ``stable`` (every variant proved stable), ``verdict`` (``"unstable"`` if one is,
        else ``"undecided"`` if one is, else ``"stable"``), ``max_pole_modulus`` (the
        largest over the variants) and ``variants``: name (or label, for variants without
        ids) -> that variant's whole mapping (its poles beside its own margins). Both have
        ``text``, the printed report.

    """
    from .theory.stability import stability_report

    pairs = [(label, v) for label, v in scene.variants()]
    names = [v.name for _, v in pairs]
    unique = len(set(names)) == len(names)  # variants without ids share the scene's name
    reports = {(v.name if unique else label): stability_report(v, margins=margins)
               for label, v in pairs}
    if len(reports) == 1:
        out = next(iter(reports.values())).to_dict()
    else:
        verdicts = {r.verdict for r in reports.values()}
        moduli = [r.max_pole_modulus for r in reports.values()]
        out = {
            "stable": all(r.stable for r in reports.values()),
            "verdict": next(v for v in ("unstable", "undecided", "stable") if v in verdicts),
            "max_pole_modulus": (float(max(moduli)) if all(map(math.isfinite, moduli))
                                 else math.nan),
            "variants": {name: r.to_dict() for name, r in reports.items()},
        }
    out["scene"] = scene.name
    out["text"] = "\n".join(r.format() for r in reports.values())
    return out


def write_margin(scene: Scene, out_dir: str | Path | None = None, *,
                 rule: str = "hapfid margin") -> list[Path]:
    """Write :func:`margin_summary` as ``margin.json``, ``margin.txt`` and ``margin.html``.

    The HTML page is what the workflow's report shows (stability and passivity on the page,
    not only in a log).

    Parameters
    ----------
    scene : Scene
        The display.
    out_dir : path, optional
        Output directory (default :func:`display_dir`).
    rule : str
        What made the files, for their provenance.

    Returns
    -------
    list of Path

    """
    import html

    from .provenance import write_sidecar

    out = display_dir(scene, out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = margin_summary(scene)
    js, txt, page = out / "margin.json", out / "margin.txt", out / "margin.html"
    js.write_text(json.dumps(summary, indent=2) + "\n")
    txt.write_text(summary["text"] + "\n")
    verdict = "stable" if summary["stable"] else "UNSTABLE"
    color = "#1a7f37" if summary["stable"] else "#b3261e"
    page.write_text(
        f"<html><body><h2 style='color:{color}'>{html.escape(scene.name)}: {verdict}</h2>"
        f"<pre>{html.escape(summary['text'])}</pre></body></html>\n"
    )
    return [js, txt, page, write_sidecar(js, _record(rule, scene, None, {}), [js, txt, page])]


def stability_warnings(scene: Scene) -> list[str]:
    """One line per variant that is unstable (exact poles) or generates energy (Re Z < 0).

    What the CLI and the workflow print on the console (not only into a log).

    Parameters
    ----------
    scene : Scene
        The display.

    Returns
    -------
    list of str
        Empty for a stable, passive display.

    """
    import numpy as np

    from .theory import closed_loop_impedance
    from .theory.passivity import energy_generating_bands
    from .theory.stability import continuous_oracle, max_pole_modulus, stability_verdict

    lines = []
    for _, variant in scene.variants():
        oracle = continuous_oracle(variant)
        sampled = variant.has("sampling")
        if sampled:
            verdict = stability_verdict(variant)
            if verdict != "stable":
                rho = max_pole_modulus(variant)
                lines.append(
                    f"WARNING: {variant.name} is {verdict.upper()}: closed-loop pole |z| = "
                    f"{rho:.4f} (b + B - K tau = {oracle.margin_Ns_per_m:+.4g} N s/m); its "
                    f"captures diverge. `hapfid margin {scene.source}` gives the delay, sample "
                    "period and cut-off that keep it stable")
        elif not oracle.stable:
            lines.append(f"WARNING: {variant.name} is beyond K (T/2 + t_d) < b + B "
                         f"(margin {oracle.margin_Ns_per_m:+.4g} N s/m)")
        top = math.pi / variant.sample_period_s if sampled else variant.band["omega_max_rad_s"]
        grid = np.geomspace(min(variant.band["omega_min_rad_s"], top / 10), top, 1000)[:-1]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            Z = closed_loop_impedance(variant, grid, "hybrid" if sampled else "continuous")
        bands = energy_generating_bands(Z, grid)
        if bands:
            shown = ", ".join(f"{a:.4g}-{b:.4g}" for a, b in bands[:3])
            lines.append(f"WARNING: {variant.name} is not passive: Re Z < 0 on {shown} rad/s "
                         "(it generates energy there)")
    return lines


# --- estimate ---------------------------------------------------------------------------------
def group_captures(captures: Sequence[str | Path], scene: Scene | None = None
                   ) -> dict[str, tuple[Scene, list[str]]]:
    """Captures grouped by the scene (variant) they are of.

    Parameters
    ----------
    captures : sequence of path
        Capture files.
    scene : Scene, optional
        The scene they are of; without it, each capture's own recorded scene is used (every
        capture made by hapfid records it) and a variant of ``scene`` is matched by name.

    Returns
    -------
    dict
        Variant name -> (scene, capture paths).

    Raises
    ------
    CaptureError
        When a capture records no scene and none is given.

    """
    from .capture.logs import read_capture
    from .exceptions import CaptureError

    variants = {v.name: v for _, v in scene.variants()} if scene is not None else {}
    groups: dict[str, tuple[Scene, list[str]]] = {}
    for path in captures:
        info = read_capture(path).info
        name = info.get("scene_name")
        if scene is not None:
            chosen = variants.get(name) or (scene if len(variants) == 1 else None)
            if chosen is None:
                chosen = next(iter(variants.values()))
        elif isinstance(info.get("scene"), Mapping):
            chosen = Scene.from_dict(info["scene"], source=f"{path} (recorded scene)")
        else:
            raise CaptureError(
                f"{path}: the capture records no scene; give it with --scene SCENE_FILE"
            )
        groups.setdefault(chosen.name, (chosen, []))[1].append(str(path))
    return groups


def estimate_display(
    captures: Sequence[str | Path],
    scene: Scene,
    *,
    settings: Mapping[str, Any] | None = None,
    sysid: Mapping[str, Any] | None = None,
    low_fraction: float = 0.2,
):
    """Estimate, identification and measured-vs-theory comparison of one condition.

    Parameters
    ----------
    captures : sequence of path
        Capture files of the scene (all of one variant).
    scene : Scene
        The condition.
    settings : mapping, optional
        Estimate settings (default :data:`DEFAULT_ESTIMATE`), passed to
        :func:`hapfid.condition.estimate_condition`.
    sysid : mapping, optional
        Settings of :func:`hapfid.identify_mbk` (default ``cutoff_hz=20``).
    low_fraction : float
        "In-band" ES and low-frequency ED are means over the trusted frequencies up to this
        fraction of ``w_s* = sqrt(K/m)`` (of the band's top for a damper).

    Returns
    -------
    tuple
        ``(response, sysid_table, comparison_table)``: the pooled
        :class:`~hapfid.estimate.FrequencyResponse`, one row per capture of identified
        ``m, b, k`` (with standard errors; a row with ``error`` when the identification
        refuses), and the measured-vs-theory table (quantity, measured, theory, difference).

    """
    import numpy as np
    import pandas as pd

    from .capture.logs import read_capture
    from .condition import estimate_condition
    from .exceptions import IdentificationError
    from .sysid import identify_mbk
    from .theory import closed_loop_impedance, effective_impedances, impedance_function

    settings = dict(DEFAULT_ESTIMATE if settings is None else settings)
    response = estimate_condition(list(captures), scene, **settings)
    rows = []
    for path in captures:
        try:
            est = identify_mbk(read_capture(path), **dict(sysid or {"cutoff_hz": 20.0}))
            rows.append({"capture": str(path), **est.as_record(), "error": ""})
        except IdentificationError as exc:
            rows.append({"capture": str(path), "error": str(exc)})
    sysid_table = pd.DataFrame(rows)
    w = response.omega
    Z = closed_loop_impedance(scene, w)
    theory = effective_impedances(Z, w, evaluate=impedance_function(scene))
    measured = response.effective()
    top = (math.sqrt(scene.K / scene.m) if scene.K > 0 else w[-1]) * low_fraction
    low = response.trusted & (w <= max(top, w[0]))
    trusted = response.trusted
    comparison = []

    def add(quantity: str, unit: str, mask: np.ndarray, est: np.ndarray, th: np.ndarray) -> None:
        if mask.any():
            m, t = float(np.mean(est[mask])), float(np.mean(th[mask]))
            comparison.append({"quantity": quantity, "unit": unit, "measured": m,
                               "theory": t, "difference": m - t,
                               "frequencies": int(mask.sum())})

    if scene.K > 0:
        add("ES in band", "N/m", low, measured.ES, theory.ES)
    add("ED at low frequency", "N s/m", low, measured.ED, theory.ED)
    rel = np.abs(response.Z - Z) / np.abs(Z)
    if trusted.any():
        comparison.append({"quantity": "median |Z - Z_theory| / |Z_theory|", "unit": "1",
                           "measured": float(np.median(rel[trusted])), "theory": 0.0,
                           "difference": float(np.median(rel[trusted])),
                           "frequencies": int(trusted.sum())})
    ok = sysid_table[sysid_table["error"] == ""] if "error" in sysid_table else sysid_table
    if len(ok):
        for col, quantity, unit in (("mass_kg", "identified m", "kg"),
                                    ("damping_Ns_per_m", "identified b", "N s/m"),
                                    ("stiffness_N_per_m", "identified k", "N/m")):
            comparison.append({"quantity": quantity, "unit": unit,
                               "measured": float(ok[col].mean()), "theory": math.nan,
                               "difference": math.nan, "frequencies": 0})
    return response, sysid_table, pd.DataFrame(comparison)


def write_estimates(
    captures: Sequence[str | Path],
    out_dir: str | Path | None = None,
    *,
    scene: Scene | None = None,
    settings: Mapping[str, Any] | None = None,
    sysid: Mapping[str, Any] | None = None,
    progress: bool = False,
    rule: str = "hapfid estimate",
    root: str | Path | None = None,
) -> list[Path]:
    """Estimate every condition of ``captures`` and write its outputs.

    For each condition ``{name}``: ``estimates/{name}.parquet`` (the pooled estimate),
    ``sysid_{name}.csv`` (per-capture identification), ``measured_vs_theory_{name}.csv``
    (measured vs theory) and ``measured_{name}.pdf``/``.png`` (the estimate over its theory),
    each with its provenance sidecar.

    Parameters
    ----------
    captures : sequence of path
        Capture files (any scene; grouped by :func:`group_captures`).
    out_dir : path, optional
        Output directory (default :func:`display_dir` of each condition's base scene).
    scene : Scene, optional
        The scene of the captures (default: the one each capture records).
    settings, sysid : mapping, optional
        See :func:`estimate_display`.
    progress : bool
        Show a progress bar over the conditions.
    rule : str
        What made the files, for their provenance.
    root : path, optional
        The project folder the default output directories are in (default: the current
        folder; :mod:`hapfid.project`).

    Returns
    -------
    list of Path

    """
    import matplotlib.pyplot as plt

    from .condition import write_estimate
    from .plots.measured import estimate_figure
    from .plots.style import save_figure
    from .provenance import write_sidecar

    written: list[Path] = []
    groups = group_captures(captures, scene)
    for name in _progress(sorted(groups), "estimate", progress):
        condition, paths = groups[name]
        out = (Path(out_dir) if out_dir is not None
               else Path(root if root is not None else "", display_dir(scene or condition)))
        out.mkdir(parents=True, exist_ok=True)
        response, sysid_table, comparison = estimate_display(
            paths, condition, settings=settings, sysid=sysid)
        params = {"condition": name, "settings": dict(settings or DEFAULT_ESTIMATE),
                  "sysid": dict(sysid or {"cutoff_hz": 20.0})}
        record = _record(rule, condition, {"captures": paths}, params)
        est = out / "estimates" / f"{name}.parquet"
        est.parent.mkdir(parents=True, exist_ok=True)
        written.append(write_estimate(response, est, record))
        tables = ((sysid_table, f"sysid_{name}"), (comparison, f"measured_vs_theory_{name}"))
        for table, stem in tables:
            csv = out / f"{stem}.csv"
            table.to_csv(csv, index=False, float_format="%.10g", lineterminator="\n")
            written += [csv, write_sidecar(csv, record, [csv])]
        fig = estimate_figure([(name, condition, response)])
        try:
            written += save_figure(fig, out / f"measured_{name}", record)
        finally:
            plt.close(fig)
    return written
