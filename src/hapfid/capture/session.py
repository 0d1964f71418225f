"""Device sessions: the workflow's ``snakemake capture_device``, run by run from one port.

The ``device:`` section of ``config/config.yaml`` names a serial port and the scenes (one
variant each: the one the board's ``scene_config.h`` renders) whose on-device excitation is
recorded, ``runs`` times each, into ``data/captures/{variant}/dev{k}.parquet`` through the
journal of :func:`hapfid.capture.link.record_run`. A session only adds what is missing
(``dev0`` .. ``dev{runs-1}``; an existing capture is kept, never replaced), and it is never part
of a plain run: captures are inputs. A port that cannot be opened, or a device that sends
nothing, ends the session with one line (:attr:`SessionReport.no_device`) and nothing written:
the simulated runs stand.

:func:`device_plan` needs only the standard library and PyYAML (the Snakefile calls it at
parse time); :func:`capture_device` imports the link.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .layout import CAPTURE_DIR, scene_name, variant_names

__all__ = ["DeviceRun", "SessionReport", "capture_device", "device_plan", "device_run_name"]


def device_run_name(k: int) -> str:
    """The name of a session's run ``k``: ``dev{k}``.

    Parameters
    ----------
    k : int

    Returns
    -------
    str
    """
    return f"dev{int(k)}"


@dataclass(frozen=True)
class DeviceRun:
    """One scene variant of a session and its runs.

    Attributes
    ----------
    scene_file : str
        The scene file.
    scene_name : str
        The variant the device renders (``{name}-{id}``, or the scene's name).
    runs : int
        Captures wanted: ``dev0`` .. ``dev{runs-1}``.
    """

    scene_file: str
    scene_name: str
    runs: int

    def paths(self, capture_dir: str | Path = CAPTURE_DIR) -> list[Path]:
        """The captures of this entry, ``{capture_dir}/{scene_name}/dev{k}.parquet``.

        Parameters
        ----------
        capture_dir : str or Path

        Returns
        -------
        list of Path
        """
        return [Path(capture_dir, self.scene_name, f"{device_run_name(k)}.parquet")
                for k in range(self.runs)]


def device_plan(entries: Iterable[Mapping[str, Any]], runs: int = 1) -> list[DeviceRun]:
    """The session's variants: one per ``device.scenes`` entry.

    Parameters
    ----------
    entries : iterable of mapping
        ``[{scene: FILE, variant: ID (optional), runs: N (optional)}, ...]``.
    runs : int
        Runs of an entry that does not give its own, or gives null (``device.runs``).

    Returns
    -------
    list of DeviceRun

    Raises
    ------
    ValueError
        If a scene with several variants gives none (the device renders one at a time), a
        variant is unknown, or two entries name the same variant.
    """
    plan: list[DeviceRun] = []
    for i, entry in enumerate(entries):
        scene_file = str(entry["scene"])
        names = variant_names(scene_file)
        variant = entry.get("variant")
        if variant is None:
            if len(names) > 1:
                raise ValueError(
                    f"device.scenes[{i}]: {scene_file} has {len(names)} variants "
                    f"({', '.join(names)}); a device renders one at a time: give "
                    "variant: ID, the one its firmware was built for (scene_config.h)"
                )
            name = names[0]
        else:
            candidates = [str(variant), f"{scene_name(scene_file)}-{variant}"]
            found = [n for n in candidates if n in names]
            if not found:
                raise ValueError(f"device.scenes[{i}]: {scene_file} has no variant "
                                 f"{variant!r} (its variants: {', '.join(names)})")
            name = found[0]
        if any(p.scene_name == name for p in plan):
            raise ValueError(f"device.scenes[{i}]: {name} is listed twice")
        own = entry.get("runs")
        plan.append(DeviceRun(scene_file, name, int(runs if own is None else own)))
    return plan


@dataclass
class SessionReport:
    """What a session did.

    Attributes
    ----------
    written : list of Path
        Captures recorded.
    kept : list of Path
        Captures already there, left as they were.
    no_device : str or None
        Why nothing could be recorded (no port, no answer), one line; None if the device
        answered.
    summaries : list of str
        One line per recorded run (frames, link statistics, rate).
    """

    written: list[Path] = field(default_factory=list)
    kept: list[Path] = field(default_factory=list)
    no_device: str | None = None
    summaries: list[str] = field(default_factory=list)


def _align(handle: Any, timeout_s: float) -> tuple[bool, int]:
    """Read up to the end of the first valid frame: (found one, bytes read).

    A device that streams from before the port was opened is joined mid-frame; the host's
    parser would mark the first frame it keeps as resynchronized (flag bit 9), and a run
    whose first sample is flagged cannot be estimated. Reading one byte at a time up to the
    end of one frame whose CRC checks (``docs/protocol.md``) starts the run on a frame
    boundary, and tells a device that answers from one that does not, before any file is made.
    """
    import time

    from .protocol import SYNC, crc16

    deadline = time.monotonic() + timeout_s
    seen, window = 0, b""
    while time.monotonic() < deadline:
        byte = handle.read(1)
        if not byte:
            continue
        seen += 1
        window = (window + byte)[-2:]
        if window != SYNC:
            continue
        header = handle.read(2)
        seen += len(header)
        if len(header) < 2:
            continue
        body = handle.read(header[1] + 2)
        seen += len(body)
        if len(body) == header[1] + 2 and crc16(header + body[:-2]) == int.from_bytes(
                body[-2:], "little"):
            return True, seen
        window = b""
    return False, seen


def capture_device(
    plan: Iterable[DeviceRun],
    port: str,
    *,
    baudrate: int | None = None,
    silent_timeout_s: float = 3.0,
    capture_dir: str | Path = CAPTURE_DIR,
    rule: str = "snakemake capture_device",
    say: Callable[[str], Any] = print,
) -> SessionReport:
    """Record every missing run of the plan from the device on ``port``.

    The port is opened for each run (a board that resets on open starts its excitation from
    sample 0); each run records the scene's ``excitation.duration_s``, the excitation the
    device generates itself (decision 0091).

    Parameters
    ----------
    plan : iterable of DeviceRun
        From :func:`device_plan`.
    port : str
        A serial port or pyserial URL.
    baudrate : int, optional
        Line rate (default :data:`hapfid.capture.link.DEFAULT_BAUDRATE`).
    silent_timeout_s : float
        A device that sends nothing for this long is silent (allow for a board's reset).
    capture_dir : str or Path
        The capture directory (default ``data/captures``, in the workflow's directory).
    rule : str
        What made the captures, for their provenance.
    say : callable
        Called with one line per event (kept, recorded).

    Returns
    -------
    SessionReport

    Raises
    ------
    SceneError
        If a scene's excitation cannot be generated on a device (white noise, multisine) or
        the firmware cannot render it.
    LinkError
        If the device stops answering during a run (the run so far is kept in its
        ``.partial`` journal).
    CaptureError
        If an unfinished capture of a run is in the way.
    """
    from ..exceptions import LinkError
    from ..scene import load_scene
    from . import link
    from .firmware import config_header

    baud = int(baudrate or link.DEFAULT_BAUDRATE)
    report = SessionReport()
    for entry in plan:
        scene = load_scene(entry.scene_file).variant(entry.scene_name)
        config_header(scene)  # refuses what the device cannot render or generate
        n = max(1, round(float(scene.excitation["duration_s"]) / scene.sample_period_s))
        for k, path in enumerate(entry.paths(capture_dir)):
            if path.exists():
                report.kept.append(path)
                say(f"{entry.scene_name}: {path} is there: kept")
                continue
            try:
                handle, low_latency = link.open_port(port, baud)
            except LinkError as exc:
                report.no_device = f"no device: {exc}"
                return report
            try:
                answered, seen = _align(handle, silent_timeout_s)
                if not answered:
                    report.no_device = (
                        f"no device answering on {port}: "
                        + (f"{seen} bytes but no valid frame in {silent_timeout_s:g} s (check "
                           f"the baud rate, {baud})" if seen else
                           f"nothing received in {silent_timeout_s:g} s")
                    )
                    return report
                record = link.capture_record(scene, port=port, low_latency=low_latency,
                                             baudrate=baud, run=device_run_name(k),
                                             emulator=False)
                record["rule"] = rule
                path.parent.mkdir(parents=True, exist_ok=True)
                result = link.record_run(handle, path, record, n,
                                         silent_timeout_s=silent_timeout_s)
            finally:
                handle.close()
            report.written.append(result.path)
            report.summaries.append(result.summary())
            say(f"{entry.scene_name}: {result.summary()}")
    return report
