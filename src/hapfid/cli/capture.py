"""``hapfid capture``: record one run of a scene from a device, the emulator or the simulator."""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from ._project import add_root, project
from ._registry import Runner, subcommand
from ._types import add_budget, budget, file_name, integer, number, output_dir

__all__: list[str] = []


def _hex(text: str) -> int:
    return int(text, 16)


@subcommand("capture", "record one run of a scene from a device, the emulator or the simulator")
def _capture(parser: argparse.ArgumentParser) -> Runner:
    parser.add_argument("--scene", required=True, help="scene file (config/scenes/*.yaml)")
    parser.add_argument("--variant", help="variant name '{scene}-{id}' or id (default: the scene)")
    src = parser.add_mutually_exclusive_group()
    src.add_argument("--port", help="serial port or pyserial URL (default: find by --vid/--pid)")
    src.add_argument("--simulate", action="store_true", help="no device: simulate the run")
    src.add_argument("--emulate", action="store_true",
                     help="stream from the device emulator over a pty (tests the link)")
    parser.add_argument("--vid", type=_hex, default=None, help="USB vendor id, hex")
    parser.add_argument("--pid", type=_hex, default=None, help="USB product id, hex")
    parser.add_argument("--baudrate", type=integer(at_least=1), default=None,
                        help="default 921600")
    parser.add_argument("--duration", type=number(above=0, unit="s"),
                        help="run length in s (default: the scene's)")
    parser.add_argument("--run", type=file_name("run name"),
                        help="run name (default: the next free dev<N> / clisim<N> / emu<N> "
                        "with --emulate; sim<N> is reserved for the workflow's simulated runs, "
                        "emu<N> for the emulator's)")
    parser.add_argument("--out-dir", default=None, type=output_dir,
                        help="default data/captures/{scene} of the project (see --root)")
    add_root(parser)
    parser.add_argument("--silent-timeout", type=number(above=0, unit="s"), default=1.0,
                        help="seconds without a byte before the device counts as silent")
    add_budget(parser)
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    faults = parser.add_argument_group(
        "emulator faults (with --emulate; frame indices count from 0)")
    faults.add_argument("--fault-garbage", type=number(at_least=0), default=0.0,
                        metavar="FRACTION",
                        help="garbage bytes per frame byte, in bursts between frames")
    for name, what in (("crc", "sent with a corrupted byte (CRC error)"),
                       ("drop", "never sent"), ("duplicate", "sent twice"),
                       ("collide", "sent with a wrong sequence number and a valid CRC")):
        faults.add_argument(f"--fault-{name}", type=_indices, default=(), metavar="K[,K...]",
                            help=f"frames {what}")
    faults.add_argument("--fault-reset", type=integer(at_least=0), default=None, metavar="K",
                        help="the device restarts at frame K (sequence and clock from 0)")
    faults.add_argument("--fault-stall", type=_stall, default=None, metavar="K:SECONDS",
                        help="the device falls silent before frame K for SECONDS")
    faults.add_argument("--fault-disconnect", type=integer(at_least=0), default=None,
                        metavar="K",
                        help="the link is cut before frame K")
    faults.add_argument("--fault-seed", type=integer(at_least=0), default=0,
                        help="seed of the garbage")
    return _run_capture


def _indices(text: str) -> tuple[int, ...]:
    frame = integer(at_least=0)
    try:
        return tuple(frame(k) for k in text.split(",") if k.strip())
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"{text!r}: give frame indices >= 0 as K[,K...]"
                                         ) from None


def _stall(text: str) -> tuple[int, float]:
    k, _, seconds = text.partition(":")
    try:
        return integer(at_least=0)(k), number(above=0)(seconds)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"{text!r}: give K:SECONDS with K >= 0 and "
                                         "SECONDS > 0, e.g. 500:1.5") from None


def _faults(args: argparse.Namespace):  # noqa: ANN202 - a Faults, imported lazily
    from ..capture.emulator import Faults

    stall_at, stall_s = args.fault_stall or (None, 0.0)
    return Faults(garbage_fraction=args.fault_garbage, crc_errors=args.fault_crc,
                  drops=args.fault_drop, duplicates=args.fault_duplicate,
                  collisions=args.fault_collide, reset_at=args.fault_reset, stall_at=stall_at,
                  stall_s=stall_s, disconnect_at=args.fault_disconnect, seed=args.fault_seed)


def _taken(folder: Path, run: str) -> Path | None:
    """The file that holds (or is recording) run ``run``, if any."""
    for suffix in (".parquet", ".parquet.partial", ".parquet.claim"):
        if (folder / f"{run}{suffix}").exists():
            return folder / f"{run}{suffix}"
    return None


def _claim(folder: Path, run: str | None, prefix: str) -> tuple[str, Path]:
    """Claim a run name atomically: ``{run}.parquet.claim``, created with ``O_EXCL``.

    Two captures started at once cannot take the same default name (each claims the next
    free ``{prefix}<N>``), and a given ``--run`` that exists or is being recorded is refused.
    """
    import os

    from ..exceptions import CaptureError

    folder.mkdir(parents=True, exist_ok=True)
    k = 0
    while True:
        name = run or f"{prefix}{k}"
        held = _taken(folder, name)
        if held is None:
            claim = folder / f"{name}.parquet.claim"
            try:
                os.close(os.open(claim, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644))
                return name, claim
            except FileExistsError:
                held = claim
        if run is not None:
            raise CaptureError(f"--run {run}: {held} already exists (captures are never "
                               "overwritten, and a .claim is a capture being recorded): "
                               "choose another --run")
        k += 1


_CLI_RUN_OFFSET = 1000


def _run_capture(args: argparse.Namespace) -> int:
    import warnings

    from ..capture import check_run_name
    from ..scene import SceneError, StabilityWarning, load_scene
    from .display import _stability_note

    # Checked on the options: the emulator (and the simulator under it) is imported only to run.
    faulted = (args.fault_garbage, args.fault_crc, args.fault_drop, args.fault_duplicate,
               args.fault_collide, args.fault_stall, args.fault_reset is not None,
               args.fault_disconnect is not None)
    if any(faulted) and not args.emulate:
        print("hapfid capture: --fault-* options inject faults into the emulator: add --emulate",
              file=sys.stderr)
        return 2
    try:
        with warnings.catch_warnings():  # the exact verdict follows, once the budget allows
            warnings.simplefilter("ignore", StabilityWarning)
            base = load_scene(args.scene)
        names = [v.name for _, v in base.variants()]
        name = args.variant or base.name
        name = name if name in names else f"{base.name}-{name}"
        if name not in names:
            raise SceneError(f"{args.scene}: give --variant, one of {', '.join(names)}")
        scene = base.variant(name)
    except SceneError as exc:
        print(f"hapfid capture: {exc}", file=sys.stderr)
        return 2
    if args.out_dir:
        folder = Path(args.out_dir)
    else:
        found = project(args, "capture")
        if found is None:
            return 2
        folder = found.captures(scene.name)
    try:
        if args.run:
            # sim<N> belongs to the workflow's simulated runs, emu<N> to the emulator's
            check_run_name(args.run, emulated=args.emulate)
    except ValueError as exc:
        print(f"hapfid capture: --run: {exc}", file=sys.stderr)
        return 2
    _check_budget(args, scene)
    _stability_note(scene)
    run, claim = _claim(folder, args.run, "clisim" if args.simulate else
                        "emu" if args.emulate else "dev")
    try:
        return _record(args, scene, folder / f"{run}.parquet", run)
    finally:
        claim.unlink(missing_ok=True)


def _check_budget(args: argparse.Namespace, scene) -> None:  # noqa: ANN001 - a Scene
    """The exact stability verdict and a simulated run (or emulated device), against the budget."""
    from ..budget import loop_roots_estimate, simulation_estimate

    limit = budget(args)
    estimates = [loop_roots_estimate(scene)]
    if args.simulate or args.emulate:
        estimates.append(simulation_estimate(scene, args.duration
                                             or scene.excitation["duration_s"]))
    for estimate in filter(None, estimates):
        limit.check(estimate, f"{args.scene} ({scene.name})")


def _record(args: argparse.Namespace, scene, path: Path, run: str) -> int:  # noqa: ANN001
    """Record (or simulate) run ``run`` of ``scene`` into ``path``."""
    from tqdm import tqdm

    from ..capture import link, simulate_run
    from ..capture.emulator import DeviceEmulator

    if args.simulate:
        # Each CLI run draws its own noise: run index 1000 + N for clisim<N>, clear of the
        # workflow's sim<N> runs (seeds from the run index, run_seed), so no two runs repeat.
        digits = re.search(r"(\d+)$", run)
        index = _CLI_RUN_OFFSET + (int(digits.group(1)) if digits else 0)
        capture = simulate_run(args.scene, scene.name, index, path, duration_s=args.duration)
        print(f"no device attached: simulated {len(capture)} samples of {scene.name} "
              f"into {path} (source: simulator)", file=sys.stderr)
        return 0
    n = round((args.duration or scene.excitation["duration_s"]) / scene.sample_period_s)
    baud = args.baudrate or link.DEFAULT_BAUDRATE
    emulator = DeviceEmulator(scene, args.duration, faults=_faults(args)) if args.emulate else None
    try:
        with _port_path(args, emulator) as url:
            port, low_latency = link.open_port(url, baud)
            record = link.capture_record(scene, port=url, low_latency=low_latency,
                                         baudrate=baud, run=run, emulator=bool(emulator))
            if emulator:
                emulator.start()
            with tqdm(total=n, unit="frame", disable=args.no_progress, file=sys.stderr) as bar:
                try:
                    result = link.record_run(port, path, record, n,
                                             silent_timeout_s=args.silent_timeout,
                                             progress=bar.update)
                finally:
                    port.close()
    except link.LinkError as exc:
        print(f"hapfid capture: {exc}", file=sys.stderr)
        return 1
    print(result.summary(), file=sys.stderr)
    if emulator:
        print(f"{run}: an emulated run (source: emulator), never pooled with device runs unless "
              "capture.pool_emulated is set in config/config.yaml", file=sys.stderr)
    return 0


def _port_path(args: argparse.Namespace, emulator):  # noqa: ANN202 - a context manager
    from contextlib import nullcontext

    from ..capture import link

    if emulator is not None:
        return emulator.open_pty()
    if args.port:
        return nullcontext(args.port)
    return nullcontext(
        link.find_port(args.vid or link.DEFAULT_VID, args.pid or link.DEFAULT_PID)
    )
