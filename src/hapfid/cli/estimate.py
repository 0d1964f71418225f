"""``hapfid estimate``: estimate, identification and measured-vs-theory of captures of any scene."""

from __future__ import annotations

import argparse
import sys

from ._project import add_root, project
from ._registry import Runner, subcommand
from ._types import integer, number, output_dir

__all__: list[str] = []


@subcommand("estimate", "impedance estimate, sysid and measured-vs-theory figure of captures")
def _estimate(parser: argparse.ArgumentParser) -> Runner:
    parser.add_argument("captures", nargs="*", metavar="CAPTURE",
                        help="capture files (.parquet), e.g. data/captures/my_display/*.parquet "
                             "(default with --scene: every capture of its variants in the "
                             "project, emulated runs emu<N> left out)")
    parser.add_argument("--scene", default=None,
                        help="the scene file of the captures (default: the scene each capture "
                             "records)")
    parser.add_argument("-o", "--out", default=None, metavar="DIR", type=output_dir,
                        help="output directory (default: results/displays/{scene}/ of the "
                             "project, see --root)")
    parser.add_argument("--method", choices=["welch", "h1", "paper"], default=None,
                        help="frequency-domain estimator (default: hapfid.estimate_impedance's, "
                             "segment-averaged H1 'welch')")
    parser.add_argument("--window-points", type=integer(at_least=1), default=None,
                        help="smoothing window in DFT bins of methods h1 and paper")
    parser.add_argument("--sysid-cutoff-hz", type=number(above=0, unit="Hz"), default=20.0,
                        help="low-pass of the time-domain identification (default 20 Hz)")
    add_root(parser)
    return _run_estimate


def _run_estimate(args: argparse.Namespace) -> int:
    import warnings

    from ..capture.layout import folder_captures
    from ..display import DEFAULT_ESTIMATE, write_estimates
    from ..exceptions import HapfidError, StabilityWarning
    from ..scene import load_scene

    if not args.captures and not args.scene:
        print("hapfid estimate: give capture files, or --scene SCENE to estimate every capture "
              "of it in the project", file=sys.stderr)
        return 2
    found = None
    if args.out is None or not args.captures:
        found = project(args, "estimate")
        if found is None:
            return 2
    try:
        scene = None
        if args.scene:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", StabilityWarning)
                scene = load_scene(args.scene)
        captures = list(args.captures)
        if not captures:
            for _, variant in scene.variants():
                folder = found.captures(variant.name)
                listed = folder_captures(variant.name, folder.parent)
                print(f"{variant.name}: {len(listed)} capture(s) in {folder}/", file=sys.stderr)
                captures += listed
            if not captures:
                print("hapfid estimate: no captures to estimate", file=sys.stderr)
                return 2
        given = {"method": args.method, "window_points": args.window_points}
        settings = {**DEFAULT_ESTIMATE, **{k: v for k, v in given.items() if v is not None}}
        paths = write_estimates(captures, args.out, scene=scene, settings=settings,
                                sysid={"cutoff_hz": args.sysid_cutoff_hz},
                                progress=sys.stderr.isatty(),
                                root=found.root if found is not None else None)
    except HapfidError as exc:
        print(f"hapfid estimate: {exc}", file=sys.stderr)
        return 2
    for path in paths:
        print(path)
    return 0
