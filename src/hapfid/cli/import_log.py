"""``hapfid import``: a lab's existing log (CSV, MATLAB .mat, ROS bag) as a validated capture."""

from __future__ import annotations

import argparse
import sys

from ._project import add_root, project
from ._registry import Runner, subcommand
from ._types import file_name, number, output_dir

__all__: list[str] = []

_EPILOG = """\
fields: time, position, force (exogenous f_k), command (rendered u_k, or a number such as 0),
optional seq, flags. In a .mat file name a variable (t), a struct field (log.t) or a matrix
column, 1-based (data(:,2)). Units: time s|ms|us, position m|cm|mm|um|in, forces N|mN|kN|lbf,
or a factor to SI (position=2.1e-5 for encoder counts). Example:
  hapfid import run3.csv --scene config/scenes/fig07_spring_damper_delay.yaml \\
      --variant td05ms --map time=t,position=x,force=f_ext,command=f_cmd --units time=ms,position=mm
In a ROS bag (ROS 1 .bag; ROS 2 folder, .db3 or .mcap; pip install "hapfid[rosbag]") a source
is a topic and a field path, and time comes from the header stamps (else the receive time;
time=header or time=receive to insist). The topics are joined on exact stamps, or the nearest
within half a period with --join nearest:
  hapfid import run3_bag --scene my_display.yaml --join nearest \\
      --map position=/joint_states.position[0],force=/wrench.wrench.force.x,command=/cmd.data[0]
"""


@subcommand("import", "import an existing CSV, MATLAB or ROS bag log as a validated capture")
def _import(parser: argparse.ArgumentParser) -> Runner:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = _EPILOG
    parser.add_argument("file", help="the log: .csv (with a header row), .mat (v4-v7) or a "
                        "ROS bag (.bag, a ROS 2 bag folder, .db3, .mcap)")
    parser.add_argument("--scene", required=True, help="the scene the display rendered")
    parser.add_argument("--variant", help="variant name '{scene}-{id}' or id")
    parser.add_argument("--map", required=True, dest="mapping",
                        help="field=source pairs: time=...,position=...,force=...,command=...")
    parser.add_argument("--units", default="", help="field=unit pairs (default SI)")
    parser.add_argument("--sample-period", type=number(above=0, unit="s"), default=None,
                        help="the log's sample period in s (default: the scene's; it must be "
                        "the scene's within 0.1 %%)")
    parser.add_argument("--run", type=file_name("run name"),
                        help="run name (default import-{file stem})")
    parser.add_argument("--out-dir", default=None, type=output_dir,
                        help="default data/captures/{scene} of the project (see --root)")
    add_root(parser)
    parser.add_argument("--join", choices=("exact", "nearest"), default="exact",
                        help="a bag's topics joined on exact stamps (default) or the nearest "
                        "within half a sample period")
    parser.add_argument("--allow-gaps", action="store_true",
                        help="accept lost samples (time steps of several periods)")
    return _run_import


def _run_import(args: argparse.Namespace) -> int:
    from ..capture.importer import import_log, parse_pairs
    from ..exceptions import CaptureError, SceneError

    root = None
    if args.out_dir is None:
        found = project(args, "import")
        if found is None:
            return 2
        root = found.root
    try:
        path = import_log(
            args.file, args.scene, parse_pairs(args.mapping, "--map"),
            parse_pairs(args.units, "--units"), args.out_dir, variant=args.variant,
            run=args.run, sample_period_s=args.sample_period, allow_gaps=args.allow_gaps,
            join=args.join, root=root,
        )
    except (CaptureError, SceneError) as exc:
        print(f"hapfid import: {exc}", file=sys.stderr)
        return 2
    from .. import read_capture

    cap = read_capture(path, allow_gaps=args.allow_gaps)
    print(f"imported {len(cap)} samples ({len(cap) * cap.sample_period_s:.6g} s) of "
          f"{cap.info['scene_name']} from {args.file} into {path}", file=sys.stderr)
    return 0
