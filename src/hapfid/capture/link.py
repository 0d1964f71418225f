"""The host side of the serial link: find the device, open it, record a run losslessly.

* discovery by USB VID/PID (:func:`find_port`) or an explicit port or pyserial URL;
* low-latency mode where the driver supports it (FTDI adapters otherwise batch bytes for
  16 ms), recorded in the metadata;
* chunked reads of whatever has arrived, each handed to the kernel at once in the wire
  journal (so a killed process loses nothing it had read), then framed by
  :class:`~.protocol.FrameParser` (never ``readline``) and appended to a
  :class:`~hapfid.capture.logs.CaptureWriter` that flushes and fsyncs every 0.25 s;
* a timeout that tells the two failures apart: :class:`DeviceSilentError` (the port is open but
  nothing arrives for ``silent_timeout_s``: firmware stalled, streaming off) and
  :class:`DeviceGoneError` (reading fails: unplugged, port vanished). Either way the run so far is
  flushed and kept in the ``.partial`` file.
"""

from __future__ import annotations

import socket
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import serial
from serial.tools import list_ports

from ..exceptions import CaptureError, DeviceGoneError, DeviceSilentError, LinkError
from ..provenance import creation_time, package_versions, provenance_record
from ..scene import Scene
from .logs import CAPTURE_FORMAT, CaptureWriter, check_sample_period
from .protocol import FrameParser, LinkStats, run_rows

__all__ = [
    "DEFAULT_BAUDRATE",
    "DEFAULT_PID",
    "DEFAULT_VID",
    "DeviceGoneError",
    "DevicePeriodError",
    "DeviceSilentError",
    "LinkError",
    "Recording",
    "find_port",
    "open_port",
    "record_run",
]

DEFAULT_BAUDRATE = 921600
#: pid.codes test VID/PID; set your device's with ``--vid/--pid``.
DEFAULT_VID, DEFAULT_PID = 0x1209, 0x0001


def find_port(vid: int = DEFAULT_VID, pid: int = DEFAULT_PID) -> str:
    """The serial port of the one attached USB device with this VID/PID.

    Parameters
    ----------
    vid : int, optional
        USB vendor id (default: the hapfid reference firmware's).
    pid : int, optional
        USB product id (default: the hapfid reference firmware's).

    Raises
    ------
    LinkError
        If none or several match (the message lists what is attached).

    """
    ports = list(list_ports.comports())
    hits = [p.device for p in ports if p.vid == vid and p.pid == pid]
    if len(hits) == 1:
        return hits[0]
    seen = ", ".join(f"{p.device} ({p.vid or 0:04x}:{p.pid or 0:04x})" for p in ports) or "none"
    what = "no device" if not hits else f"{len(hits)} devices ({', '.join(hits)})"
    raise LinkError(
        f"{what} with VID:PID {vid:04x}:{pid:04x} attached (ports: {seen}); "
        "give --port, or --vid/--pid of your device, or --simulate"
    )


def open_port(
    url: str, baudrate: int = DEFAULT_BAUDRATE, read_timeout_s: float = 0.02
) -> tuple[serial.SerialBase, bool]:
    """Open a port or pyserial URL (``loop://``); returns it and whether low latency is on.

    Parameters
    ----------
    url : str
        A device path (``/dev/ttyACM0``, a pty) or a pyserial URL such as ``loop://``.
    baudrate : int, optional
        Line rate in baud (ignored by native USB devices); 921600 carries the 26-byte frames at
        1 kHz with room to spare.
    read_timeout_s : float, optional
        Timeout of one ``read`` call in s; the chunk reader loops on it.

    """
    try:
        port = serial.serial_for_url(url, baudrate=baudrate, timeout=read_timeout_s)
    except (serial.SerialException, OSError, ValueError) as exc:
        raise LinkError(f"{url}: cannot open the port: {exc}") from exc
    try:
        port.set_low_latency_mode(True)
        low_latency = True
    except (AttributeError, NotImplementedError, ValueError, OSError):
        low_latency = False  # not a serial driver that has it (pty, loop://, CDC-ACM)
    return port, low_latency


@dataclass
class Recording:
    """The outcome of :func:`record_run`.

    Attributes
    ----------
    path : Path
        The finished capture (``.parquet``), or the partial journal if the run was cut short.
    stats : LinkStats
        What the parser saw on the link.
    frames_kept : int
        Sample frames written to the capture.
    elapsed_s : float
        Wall-clock duration of the run in s.
    complete : bool
        Whether the run reached ``n_samples`` and was finalized to parquet.

    """

    path: Path
    stats: LinkStats
    frames_kept: int
    elapsed_s: float
    complete: bool

    @property
    def effective_rate_hz(self) -> float:
        """Frames kept per second of wall-clock time."""
        return self.frames_kept / self.elapsed_s if self.elapsed_s > 0 else 0.0

    def summary(self) -> str:
        """One-paragraph summary: frames, bad frames, dropped frames, effective rate."""
        s = self.stats
        return (
            f"{'wrote' if self.complete else 'kept partial'} {self.path}: "
            f"{self.frames_kept} frames, "
            f"{s.crc_errors} bad frames (CRC), {s.bytes_skipped} bytes discarded in "
            f"{s.resyncs} resyncs, {s.dropped} dropped frames in {s.gaps} gaps, "
            f"{s.seq_anomalies} out-of-sequence and {s.duplicates} duplicate frames discarded, "
            f"{s.seq_resets} device resets, {s.frames_after_run} frames after the run "
            f"not written, effective rate {self.effective_rate_hz:.1f} Hz"
        )


def capture_record(
    scene: Scene, *, port: str, low_latency: bool, baudrate: int, run: str, emulator: bool
) -> dict[str, Any]:
    """Provenance record of a device run (completed on finalize with the link statistics).

    ``source`` is ``"emulator"`` for the device emulator's runs (never counted as a device's).
    """
    info = {
        "format": CAPTURE_FORMAT,
        "source": "emulator" if emulator else "device",
        "device": {"port": port, "baudrate": baudrate, "low_latency": low_latency,
                   "emulator": emulator, "firmware": None},
        "sample_period_s": scene.sample_period_s,
        "scene_name": scene.name,
        "scene_sha256": scene.sha256(),
        "scene": scene.to_dict(),
        "seed": None,
        "run": run,
        "host": socket.gethostname(),
        "start_time": creation_time(),
        "package_version": package_versions()["hapfid"],
        "complete": False,
    }
    return provenance_record(rule="hapfid capture", params={"port": port}, extra={"capture": info})


class DevicePeriodError(LinkError):
    """The device's info frame announces a sample period that is not its scene's."""


def record_run(
    port: serial.SerialBase,
    path: str | Path,
    record: dict[str, Any],
    n_samples: int,
    *,
    silent_timeout_s: float = 1.0,
    chunk_bytes: int = 4096,
    flush_interval_s: float = 0.25,
    progress: Callable[[int], Any] | None = None,
) -> Recording:
    """Record ``n_samples`` sample periods of frames from an open port into ``path``.

    The run ends when the device's sequence numbers cover ``n_samples`` (lost frames
    included, so a lossy link does not run over) and no frame is held for the frames after
    it to decide (:class:`~.protocol.FrameParser`): every frame of the run is kept; frames
    past it (the rest of the last chunk read) are counted in ``frames_after_run``. A device
    that falls silent or goes away once the frames received cover the run ends it complete.
    ``progress(k)`` is called with the number of new frames after each chunk.

    Parameters
    ----------
    port : serial.SerialBase
        An open port, as returned by :func:`open_port`.
    path : str or Path
        The capture to write (``.parquet``); its journal is ``path`` + ``.partial``.
    record : dict
        The provenance record stored in the capture's metadata (scene, source, versions);
        ``record["capture"]["sample_period_s"]`` is the scene's period, which the device's
        info frames must announce (:func:`~.logs.check_sample_period`).
    n_samples : int
        Sample periods to record (received and lost frames both count).
    silent_timeout_s : float, optional
        A device that sends nothing for this long raises :class:`DeviceSilentError`.
    chunk_bytes : int, optional
        Bytes requested per read.
    flush_interval_s : float, optional
        Longest time between two journal flushes (each one appends a batch and fsyncs).
    progress : callable, optional
        Called as ``progress(k)`` with the number of new frames after each chunk.

    Raises
    ------
    DeviceSilentError, DeviceGoneError, DevicePeriodError
        After flushing everything received to the ``.partial`` file, which is kept.

    """
    period_s = float(record["capture"]["sample_period_s"])
    parser = FrameParser(expected_period_us=round(period_s * 1e6))
    record = dict(record, capture={**record["capture"], "n_samples": int(n_samples)})
    writer = CaptureWriter(path, record, flush_interval_s=flush_interval_s, wire=True)
    run = _Run(parser, writer, record["capture"], n_samples, progress)
    start = time.monotonic()
    try:
        _read_until_covered(port, run, silent_timeout_s, chunk_bytes)
    except LinkError as exc:
        run.add(parser.finish())
        if not run.covered_all() or isinstance(exc, DevicePeriodError):
            _note(writer, parser.stats, complete=False)
            partial = writer.close(finalize=False)
            err = type(exc)(f"{exc}; {writer.rows_written} frames kept in {partial}")
            err.recording = Recording(partial, parser.stats, writer.rows_written,
                                      time.monotonic() - start, complete=False)
            raise err from exc
    else:
        run.add(parser.finish())  # the torn rest of the last chunk (never a held frame)
    _note(writer, parser.stats, complete=True)
    final = writer.close()
    elapsed = time.monotonic() - start
    return Recording(final, parser.stats, writer.rows_written, elapsed, complete=True)


@dataclass
class _Run:
    """The frames of one run so far: appended to the writer, their coverage of the run."""

    parser: FrameParser
    writer: CaptureWriter
    info: dict[str, Any]
    n_samples: int
    progress: Callable[[int], Any] | None
    first_seq: int | None = None
    covered: int = 0
    period_checked_us: int | None = None

    def add(self, cols: dict[str, Any]) -> None:
        if not len(cols["seq"]):
            return
        if self.first_seq is None:
            self.first_seq = int(cols["seq"][0])
        self.covered = int(cols["seq"][-1]) - self.first_seq + 1
        cols = run_rows(cols, self.first_seq, self.n_samples, self.parser.stats)
        self.writer.append(cols)
        if self.progress:
            self.progress(len(cols["seq"]))

    def covered_all(self) -> bool:
        """Whether the decided frames cover the run and none waits for more."""
        return self.covered >= self.n_samples and not self.parser.holding

    def check_period(self, port_name: str) -> None:
        """Refuse a device whose info frame announces another period than its scene's."""
        period_us = self.parser.stats.sample_period_us
        if period_us is None or period_us == self.period_checked_us:
            return
        self.period_checked_us = period_us
        from ..scene import Scene

        scene = Scene.from_dict(self.info["scene"], source=f"{port_name} [scene]")
        try:
            check_sample_period(period_us * 1e-6, scene,
                                f"{port_name}: the device's sample period (info frame)")
        except CaptureError as exc:
            raise DevicePeriodError(f"{exc}; set the device to the scene's period") from None


def _read_until_covered(port: serial.SerialBase, run: _Run, silent_timeout_s: float,
                        chunk_bytes: int) -> None:
    last_data = time.monotonic()
    while not run.covered_all():
        try:
            # Whatever has arrived (at least one byte, or the read timeout): lowest
            # latency, and a backlog comes back as one big chunk, which the parser
            # handles fastest, so it catches up exactly when it falls behind.
            chunk = port.read(min(chunk_bytes, max(1, port.in_waiting)))
        except (serial.SerialException, OSError) as exc:
            raise DeviceGoneError(f"{port.port}: device gone ({exc})") from exc
        now = time.monotonic()
        if not chunk:
            if now - last_data > silent_timeout_s:
                raise DeviceSilentError(
                    f"{port.port}: device silent for {silent_timeout_s} s (the port is "
                    "open: is the firmware streaming?)"
                )
            continue
        last_data = now
        run.writer.write_wire(chunk)  # in the kernel before it is parsed: survives a kill
        cols = run.parser.feed(chunk)
        run.check_period(port.port)
        run.add(cols)


def _note(writer: CaptureWriter, stats: LinkStats, complete: bool) -> None:
    info = writer.metadata["capture"]
    device = dict(info["device"], firmware=stats.firmware)
    updates: dict[str, Any] = {"link": stats.as_dict(), "complete": complete, "device": device}
    if stats.sample_period_us:
        updates["sample_period_s"] = stats.sample_period_us * 1e-6
    writer.update_info(**updates)
