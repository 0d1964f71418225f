"""``hapfid theory``, ``hapfid characterize``, ``hapfid margin``: any scene file, anywhere.

Outputs go to ``-o DIR`` (default ``results/displays/{scene}/`` of the project,
:mod:`hapfid.project`), never into a release of the paper. See ``docs/your-own-display.md``.
"""

from __future__ import annotations

import argparse
import sys

from ._project import add_root, project
from ._registry import Runner, subcommand
from ._types import BandPair, add_budget, budget, integer, number, output_dir

__all__: list[str] = []

_OUT_HELP = "output directory (default: results/displays/{scene}/ of the project, see --root)"


def _scene_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scene", help="a scene file (YAML) anywhere, e.g. examples/my_display.yaml")
    parser.add_argument("-o", "--out", default=None, metavar="DIR", type=output_dir,
                        help=_OUT_HELP)
    add_root(parser)
    add_budget(parser)


def _out(args: argparse.Namespace, scene, command: str):  # noqa: ANN202 - a Path or None
    """``-o DIR``, else the display's folder in the project (None: no project, reported)."""
    if args.out is not None:
        return args.out
    found = project(args, command)
    return None if found is None else found.displays(scene.name)


def _load(command: str, path: str, args: argparse.Namespace | None = None, times: float = 0):
    """The scene, or ``None`` after printing why it cannot be used (bad file, bad field).

    With ``args``, the exact stability verdict that the command computes ``times`` times
    (:func:`hapfid.budget.loop_roots_estimate`) is checked against the command's budget.
    """
    import warnings

    from ..budget import grid_estimate, loop_roots_estimate
    from ..exceptions import HapfidError, StabilityWarning
    from ..scene import load_scene

    try:
        with warnings.catch_warnings():
            # the exact verdict is reported by the command itself
            warnings.simplefilter("ignore", StabilityWarning)
            scene = load_scene(path)
        if args is not None:
            limit, variants = budget(args), [v for _, v in scene.variants()]
            if getattr(args, "points", None):
                limit.check(grid_estimate(args.points, len(variants)), "--points")
            for variant in variants:
                estimate = loop_roots_estimate(variant, times)
                if estimate is not None:
                    limit.check(estimate, f"{path} ({variant.name})")
        return scene
    except HapfidError as exc:
        print(f"hapfid {command}: {exc}", file=sys.stderr)
        return None


def _stability_note(scene) -> None:
    """One console line when a variant is unstable (exact poles) or not passive."""
    from ..theory.stability import continuous_oracle, max_pole_modulus, stability_verdict

    for _, variant in scene.variants():
        if not variant.has("sampling"):
            continue
        verdict = stability_verdict(variant)
        if verdict != "stable":
            rho = max_pole_modulus(variant)
            margin = continuous_oracle(variant).margin_Ns_per_m
            print(f"WARNING: {variant.name} is {verdict.upper()}: closed-loop pole |z| = "
                  f"{rho:.4f} (b + B - K tau = {margin:+.4g} N s/m); run "
                  f"`hapfid margin {scene.source}`", file=sys.stderr)


@subcommand("theory", "Bode + effective-impedance figure of any scene file (PDF, PNG, provenance)")
def _theory(parser: argparse.ArgumentParser) -> Runner:
    _scene_args(parser)
    parser.add_argument("--model", choices=["continuous", "hybrid", "both"], default="continuous",
                        help="impedance model drawn: continuous (paper eq. 1-7), hybrid "
                             "(sampled-data, Appendix) or both (as Fig. 10); default continuous")
    parser.add_argument("--points", type=integer(at_least=2), default=2000,
                        help="frequency grid points (>= 2)")
    return _run_theory


def _run_theory(args: argparse.Namespace) -> int:
    scene = _load("theory", args.scene, args, times=1)
    if scene is None:
        return 2
    from ..display import write_theory

    models = ("continuous", "hybrid") if args.model == "both" else (args.model,)
    if "hybrid" in models and not scene.has("sampling"):
        print(f"hapfid theory: {args.scene}: --model hybrid needs the sampling effect (add "
              "'sampling: {}' under effects)", file=sys.stderr)
        return 2
    out = _out(args, scene, "theory")
    if out is None:
        return 2
    _stability_note(scene)
    for path in write_theory(scene, out, models=models, n_points=args.points):
        print(path)
    return 0


@subcommand("characterize", "optimal mass-damper-spring model and ADE of any scene (CSV + JSON)")
def _characterize(parser: argparse.ArgumentParser) -> Runner:
    _scene_args(parser)
    parser.add_argument("--weight", choices=["per_decade", "linear", "log"], default="per_decade",
                        help="ADE weighting W(w): per_decade (every decade alike; default), "
                             "linear (paper eq. 9, W = 1) or log (W = log10 w)")
    parser.add_argument("--band", type=number(above=0, unit="rad/s"), nargs=2,
                        action=BandPair, metavar=("W_MIN", "W_MAX"),
                        help="characterization band in rad/s (default: the scene's band)")
    parser.add_argument("--points", type=integer(at_least=2), default=2000,
                        help="frequency grid points (>= 2)")
    parser.add_argument("--model", choices=["continuous", "hybrid"], default="continuous",
                        help="impedance model characterized (default continuous)")
    return _run_characterize


def _run_characterize(args: argparse.Namespace) -> int:
    scene = _load("characterize", args.scene, args, times=1)
    if scene is None:
        return 2
    import warnings

    import pandas as pd

    from ..display import write_characterization
    from ..exceptions import CharacterizationWarning, HapfidError

    out = _out(args, scene, "characterize")
    if out is None:
        return 2
    _stability_note(scene)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", CharacterizationWarning)  # shown below, per row
            paths = write_characterization(
                scene, out, weight=args.weight, n_points=args.points, model=args.model,
                band_rad_s=tuple(args.band) if args.band else None, progress=sys.stderr.isatty())
    except HapfidError as exc:
        print(f"hapfid characterize: {exc}", file=sys.stderr)
        return 2
    table = pd.read_csv(paths[0], keep_default_na=False)
    for row in table.itertuples():
        print(f"{row.scene}: M = {row.M_kg:.4g} kg, B = {row.B_Ns_per_m:.4g} N s/m, "
              f"K = {row.K_N_per_m:.4g} N/m, ADE = {row.ade:.4g} ({row.weight} weight, "
              f"{row.band_min_rad_s:g}-{row.band_max_rad_s:g} rad/s)")
        for note in filter(None, str(row.warnings).split(" | ")):
            print(f"  WARNING: {note}", file=sys.stderr)
    for path in paths:
        print(path)
    return 0


@subcommand("margin", "exact stability, passivity and margins (delay, sample period, cut-off)")
def _margin(parser: argparse.ArgumentParser) -> Runner:
    _scene_args(parser)
    parser.add_argument("--json", action="store_true",
                        help="print one JSON object (keys include stable, max_pole_modulus) "
                             "on stdout and write nothing")
    return _run_margin


def _run_margin(args: argparse.Namespace) -> int:
    # the verdict, then the margin searches (bounded in hapfid.theory.stability)
    scene = _load("margin", args.scene, args, times=2)
    if scene is None:
        return 2
    import json

    from ..display import margin_summary, write_margin

    if args.json:
        summary = margin_summary(scene)
        summary.pop("text")
        # JSON has no NaN or infinity: a quantity that does not exist is null
        print(json.dumps(_json_safe(summary), indent=2, allow_nan=False))
        return 0
    out = _out(args, scene, "margin")
    if out is None:
        return 2
    paths = write_margin(scene, out)
    print(paths[1].read_text(), end="")
    for path in paths:
        print(path)
    return 0


def _json_safe(value):  # noqa: ANN001, ANN202 - any JSON-like value
    """``value`` with every non-finite float replaced by ``None``."""
    import math

    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
