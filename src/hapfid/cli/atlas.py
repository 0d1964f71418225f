"""``hapfid atlas`` and ``hapfid design``: the accuracy map of a display, and design answers.

See ``docs/atlas.md``.
"""

from __future__ import annotations

import argparse
import sys

from ._registry import Runner, subcommand
from ._types import add_budget, band, budget, integer, number, output_file, tolerance

__all__: list[str] = []


def _common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scene", help="a scene file (YAML): its device and effects are used")
    parser.add_argument("--band", default=None, metavar="W1:W2", type=band,
                        help="characterization band in rad/s (default: the scene's band, "
                             "else 0.1:1000)")
    parser.add_argument("--points", type=integer(at_least=2), default=400,
                        help="log-spaced characterization grid points (default 400)")
    add_budget(parser)
    parser.add_argument("--weight", choices=["linear", "log", "per_decade"], default="linear",
                        help="ADE weight (default linear)")


def _band(args: argparse.Namespace, scene) -> tuple[float, float]:
    if args.band:
        return args.band
    band = scene.band or {}
    if band.get("omega_min_rad_s") and band.get("omega_max_rad_s"):
        return float(band["omega_min_rad_s"]), float(band["omega_max_rad_s"])
    return 0.1, 1000.0


@subcommand("atlas", "accuracy map of a display over a grid of virtual K, B (and design knobs)")
def _atlas(parser: argparse.ArgumentParser) -> Runner:
    _common(parser)
    parser.add_argument("--stiffness", required=True, metavar="MIN:MAX:N[:log]", type=_range,
                        help="virtual stiffness grid in N/m (MIN > 0)")
    parser.add_argument("--damping", required=True, metavar="MIN:MAX:N[:log]", type=_range,
                        help="virtual damping grid in N s/m")
    parser.add_argument("--delay", default=None, metavar="MIN:MAX:N", type=_range,
                        help="external delays in s (whole samples of the sample period)")
    parser.add_argument("--cutoff", default=None, metavar="MIN:MAX:N", type=_range,
                        help="velocity-filter cut-offs in rad/s")
    parser.add_argument("--sample-period", default=None, metavar="MIN:MAX:N", type=_range,
                        help="sample periods in s")
    parser.add_argument("--chunk", default=None, metavar="I/N", type=_chunk,
                        help="only chunk I of N of the points (one cluster job each; the "
                             "chunk tables concatenate to the map)")
    parser.add_argument("-o", "--out", required=True, metavar="OUT.parquet", type=output_file,
                        help="output table (parquet), one row per grid point")
    parser.add_argument("--figure", action="store_true",
                        help="also draw the accuracy maps, one figure per knob setting, "
                             "beside OUT (OUT[-setting].pdf/.png/.prov.json)")
    return _run_atlas


def _run_atlas(args: argparse.Namespace) -> int:
    from .display import _load

    scene = _load("atlas", args.scene)
    if scene is None:
        return 2
    import math
    from pathlib import Path

    from ..atlas import accuracy_atlas, parse_range
    from ..budget import atlas_estimate, loop_degree
    from ..exceptions import HapfidError

    try:
        knobs = {name: parse_range(text) for name, text in (
            ("delay_s", args.delay), ("cutoff_rad_s", args.cutoff),
            ("sample_period_s", args.sample_period)) if text}
        stiffness, damping = parse_range(args.stiffness), parse_range(args.damping)
        points = stiffness.size * damping.size * math.prod(v.size for v in knobs.values())
        limit = budget(args)
        # the verdict of every point: the loop's degree at the largest delay of the map
        delay = float(max(knobs.get("delay_s", [scene.delay_s])))
        period = float(min(knobs.get("sample_period_s", [scene.sample_period_s])))
        degree = loop_degree(scene, delay, period) if scene.has("sampling") else 0
        limit.check(atlas_estimate(points, args.points, (args.chunk or (0, 1))[1], limit,
                                   degree), f"--stiffness {args.stiffness} --damping "
                    f"{args.damping}")
        table = accuracy_atlas(
            scene, stiffness, damping, band_rad_s=_band(args, scene),
            n_points=args.points, weight=args.weight, knobs=knobs, chunk=args.chunk)
    except HapfidError as exc:
        print(f"hapfid atlas: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    table.to_parquet(out)
    if args.figure:
        for path in _figures(table, out, scene, args):
            print(path)
    a = table.attrs
    print(f"{out}: {len(table)} points in {a['wall_s']:.2f} s (fits {a['fit_s']:.2f} s, "
          f"{a['fallbacks']} cvxpy fallbacks); stable {table['stable'].mean():.0%}, "
          f"passive in band {table['passive_in_band'].mean():.0%}")
    return 0


def _chunk(text: str) -> tuple[int, int]:
    try:
        i, n = (int(v) for v in text.split("/"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: give I/N, e.g. 0/4") from None
    if not 0 <= i < n:
        raise argparse.ArgumentTypeError(f"{text!r}: give I/N with 0 <= I < N, e.g. 0/4")
    return i, n


def _range(text: str) -> str:
    """A grid ``MIN:MAX:N[:log]`` or ``V1,V2,...`` of finite values (hapfid.atlas.parse_range).

    The text is kept (the figures' provenance records it); the runner parses it again.
    """
    import numpy as np

    from ..atlas import parse_range
    from ..exceptions import SceneError

    try:
        values = parse_range(text)
    except SceneError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    if not np.all(np.isfinite(values)):
        raise argparse.ArgumentTypeError(f"{text!r}: every value must be a finite number")
    return text


def _figures(table, out, scene, args: argparse.Namespace) -> list:
    """One accuracy-map figure per knob setting of the table, beside the table."""
    from ..atlas import KNOBS
    from ..plots import save_figure
    from ..plots.atlas import atlas_figure
    from ..provenance import provenance_record

    knobs = [k for k in KNOBS if k in table.columns]
    groups = table.groupby(knobs) if knobs else [((), table)]
    paths = []
    for values, part in groups:
        values = values if isinstance(values, tuple) else (values,)
        label = "_".join(f"{k}{v:g}".replace(".", "p") for k, v in zip(knobs, values, strict=True))
        stem = out.with_suffix("") if not label else out.with_name(f"{out.stem}-{label}")
        shown = ", ".join(f"{k} = {v:g}" for k, v in zip(knobs, values, strict=True))
        title = f"{scene.name}: {shown}" if shown else scene.name
        record = provenance_record(rule="hapfid atlas", inputs={"scene": args.scene},
                                   params={"stiffness": args.stiffness, "damping": args.damping,
                                           "points": args.points, "weight": args.weight})
        paths += save_figure(atlas_figure(part, title=title), stem, record)
    return paths


@subcommand("design", "largest delay, longest sample period, cut-off range within a tolerance")
def _design(parser: argparse.ArgumentParser) -> Runner:
    _common(parser)
    parser.add_argument("--stiffness", type=number(above=0, unit="N/m"), required=True,
                        help="virtual K in N/m")
    parser.add_argument("--damping", type=number(at_least=0, unit="N s/m"), required=True,
                        help="virtual B in N s/m")
    parser.add_argument("--tolerance", default="10%", type=tolerance,
                        help="largest relative error of the characterized K and B (default 10%%)")
    return _run_design


def _run_design(args: argparse.Namespace) -> int:
    from .display import _load

    scene = _load("design", args.scene)
    if scene is None:
        return 2
    from ..atlas import design_limits, format_design
    from ..exceptions import HapfidError

    try:
        answer = design_limits(scene, args.stiffness, args.damping, tolerance=args.tolerance,
                               band_rad_s=_band(args, scene), n_points=args.points,
                               weight=args.weight)
    except HapfidError as exc:
        print(f"hapfid design: {exc}", file=sys.stderr)
        return 2
    print(format_design(answer))
    return 0
