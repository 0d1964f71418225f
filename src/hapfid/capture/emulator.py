"""A device emulator: the simulator's run streamed as protocol frames, at the device's rate.

It stands in for the firmware so the serial link is tested end to end without hardware:
over a real pseudo-terminal (:meth:`DeviceEmulator.open_pty`, the host opens the slave path
as it would ``/dev/ttyACM0``) or over pyserial's ``loop://`` (:meth:`DeviceEmulator.stream`
into the port object). It injects the faults a real link has: garbage bytes, frames with a
corrupted byte (CRC errors), dropped frames, duplicates, frames with a valid CRC and a
wrong sequence number (collisions), a device restart, stalls and a disconnect, and reports
exactly what it injected so tests can hold the host to it. Like a device, it does not stop
at the run's last sample: :data:`TAIL_FRAMES` more frames follow (the host counts them in
``frames_after_run``), so a fault on the run's last frames is decided like any other.
"""

from __future__ import annotations

import os
import threading
import time
import tty
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from .. import __version__
from ..scene import Scene
from ..simulation import simulate
from .protocol import (
    RESYNC_CONFIRM,
    SAMPLE_FRAME_BYTES,
    SYNC,
    crc16,
    encode_info,
    encode_samples,
)

__all__ = ["EMULATOR_FIRMWARE", "TAIL_FRAMES", "DeviceEmulator", "EmulatorReport", "Faults"]

#: The firmware identifier the emulator announces in its info frames.
EMULATOR_FIRMWARE = f"hapfid-emulator/{__version__}"
_MEAN_BURST = 4.5  # garbage bursts are 1-8 bytes long
#: Frames streamed after the run (a device streams on until it is switched off): enough for
#: the host to decide a fault on the run's last frames (a restart needs three in a row).
TAIL_FRAMES = 2 * RESYNC_CONFIRM + 2


@dataclass(frozen=True)
class Faults:
    """Faults to inject, by frame index (0 = the run's first sample).

    Attributes
    ----------
    garbage_fraction : float
        Garbage bytes per frame byte on average, in bursts of 1-8 random bytes between frames.
    crc_errors : tuple of int
        Frames sent with one payload byte flipped.
    drops : tuple of int
        Frames never sent (their sequence numbers are skipped).
    stall_at, stall_s : int or None, float
        Before frame ``stall_at`` the device falls silent for ``stall_s`` seconds.
    disconnect_at : int or None
        The link is cut before frame ``disconnect_at`` is sent.
    duplicates : tuple of int
        Frames sent twice in a row (a retransmission).
    collisions : tuple of int
        Frames sent with a wrong sequence number and a matching CRC (a CRC-16 collision on
        a corrupted frame): the host cannot tell them by the CRC.
    collision_jump : int
        How far a collision moves the sequence number (wraps at 65536).
    collision_clock : bool
        A collision moves the timestamp by as many periods, so the frame's clock agrees with
        its wrong sequence number.
    first_info_at : int
        The first info frame comes before this frame (0: before any sample); later ones
        every ``info_every_s``.
    reset_at : int or None
        The device restarts at frame ``reset_at``: from there its sequence numbers and
        timestamps start again from 0.
    seed : int
        Seed of the garbage.

    """

    garbage_fraction: float = 0.0
    crc_errors: tuple[int, ...] = ()
    drops: tuple[int, ...] = ()
    stall_at: int | None = None
    stall_s: float = 0.0
    disconnect_at: int | None = None
    duplicates: tuple[int, ...] = ()
    collisions: tuple[int, ...] = ()
    collision_jump: int = 20_000
    collision_clock: bool = False
    first_info_at: int = 0
    reset_at: int | None = None
    seed: int = 0


@dataclass
class EmulatorReport:
    """What the emulator sent and injected.

    Attributes
    ----------
    frames_total : int
        Sample frames of the run, including those dropped on purpose (not the tail).
    frames_sent : int
        Sample frames of the run written to the link (intact or not; not the tail).
    info_frames : int
        Info frames (sample period, firmware id) written.
    garbage_bytes : int
        Bytes of injected garbage.
    garbage_bursts : int
        Number of garbage bursts injected.
    crc_errors : int
        Frames sent with a deliberately corrupted CRC.
    dropped : int
        Frames left out on purpose (the host sees a gap in the sequence numbers).
    duplicated, collided : int
        Frames sent twice, and frames sent with a wrong sequence number and a valid CRC.
    disconnected_after : int or None
        Frame count after which the emulator hung up, or None if it did not.
    sent_seq : list of int
        Sequence numbers of the run's frames sent intact, in order.
    tail_sent : int
        Frames written after the run's last one.

    """

    frames_total: int = 0
    frames_sent: int = 0
    info_frames: int = 0
    garbage_bytes: int = 0
    garbage_bursts: int = 0
    crc_errors: int = 0
    dropped: int = 0
    duplicated: int = 0
    collided: int = 0
    disconnected_after: int | None = None
    sent_seq: list[int] = field(default_factory=list, repr=False)
    tail_sent: int = 0

    def as_dict(self) -> dict[str, Any]:
        """Plain mapping, without the per-frame list."""
        out = asdict(self)
        out.pop("sent_seq")
        return out


class DeviceEmulator:
    """Emulate a device rendering ``scene``: simulate the run, then stream it as frames.

    Parameters
    ----------
    scene : Scene
        The scene the emulated device renders (simulated with :func:`hapfid.simulate`).
    duration_s, seed : optional
        Run length and seed (defaults: the scene's).
    faults : Faults
        What to inject.
    info_every_s : float
        Period of the info frames (sample period, firmware), the first before any sample.

    """

    def __init__(
        self,
        scene: Scene,
        duration_s: float | None = None,
        seed: int | None = None,
        faults: Faults | None = None,
        info_every_s: float = 1.0,
    ) -> None:
        self.scene = scene
        self.capture = simulate(scene, duration_s, seed=seed)
        self.faults = faults or Faults()
        d = self.capture.data
        self.sample_period_us = round(scene.sample_period_s * 1e6)
        n = len(d)
        wire_seq = np.arange(n + TAIL_FRAMES, dtype=np.int64)
        if self.faults.reset_at is not None:  # the device restarts: its counters from 0
            wire_seq = np.where(wire_seq >= self.faults.reset_at,
                                wire_seq - self.faults.reset_at, wire_seq)
        # The tail holds the last position with no force: samples past the run.
        hold = lambda col: np.r_[col, np.full(TAIL_FRAMES, col[-1] if n else 0.0)]  # noqa: E731
        self.frames = encode_samples(
            wire_seq, wire_seq * self.sample_period_us, hold(d["position_m"].to_numpy()),
            np.r_[d["force_command_N"].to_numpy(), np.zeros(TAIL_FRAMES)],
            np.r_[d["force_exogenous_N"].to_numpy(), np.zeros(TAIL_FRAMES)],
            np.r_[d["flags"].to_numpy(), np.zeros(TAIL_FRAMES, np.uint16)],
        )
        self.info = encode_info(self.sample_period_us, EMULATOR_FIRMWARE)
        self.info_every = max(1, round(info_every_s / scene.sample_period_s))
        self.report = EmulatorReport(frames_total=n)
        self.started = threading.Event()

    def start(self) -> None:
        """Power the device on: streaming over :meth:`open_pty` begins now.

        The host opens the port first (opening flushes what the port had buffered), as a
        host would open the port before switching the device on.
        """
        self.started.set()

    def _payload(self, k: int, rng: np.random.Generator) -> bytes:
        """The bytes sent for frame ``k``: info, garbage, then the (maybe corrupted) frame.

        Faults are injected into the run's frames only; the tail after it is sent clean.
        """
        f, rep = self.faults, self.report
        out = b""
        if k == f.first_info_at or (k > f.first_info_at and k % self.info_every == 0):
            out += self.info
            rep.info_frames += 1
        if k >= rep.frames_total:
            rep.tail_sent += 1
            return out + self.frames[k]
        p_burst = f.garbage_fraction * SAMPLE_FRAME_BYTES / _MEAN_BURST
        if p_burst and rng.random() < p_burst:
            burst = rng.integers(0, 256, int(rng.integers(1, 9)), dtype=np.uint8).tobytes()
            out += burst
            rep.garbage_bytes += len(burst)
            rep.garbage_bursts += 1
        if k in f.drops:
            rep.dropped += 1
            return out
        frame = self.frames[k]
        if k in f.crc_errors:
            i = 4 + int(rng.integers(0, SAMPLE_FRAME_BYTES - 6))  # a payload byte
            frame = frame[:i] + bytes([frame[i] ^ 0xFF]) + frame[i + 1 :]
            rep.crc_errors += 1
        elif k in f.collisions:
            frame = self._collided(frame)
            rep.collided += 1
        else:
            rep.sent_seq.append(k)
        rep.frames_sent += 1
        if k in f.duplicates:
            frame = frame + frame
            rep.duplicated += 1
        return out + frame

    def _collided(self, frame: bytes) -> bytes:
        """The frame with its sequence number (and maybe clock) moved and a matching CRC."""
        f = self.faults
        seq = (int.from_bytes(frame[4:6], "little") + f.collision_jump) % 65536
        ts = int.from_bytes(frame[6:10], "little")
        if f.collision_clock:
            ts = (ts + f.collision_jump * self.sample_period_us) % 2**32
        body = frame[2:4] + seq.to_bytes(2, "little") + ts.to_bytes(4, "little") + frame[10:-2]
        return SYNC + body + crc16(body).to_bytes(2, "little")

    def stream(
        self,
        write: Callable[[bytes], Any],
        realtime: bool = True,
        stop: threading.Event | None = None,
    ) -> EmulatorReport:
        """Write the run through ``write``, paced at the device's rate unless not ``realtime``.

        Frames due since the last wake-up are written together, as a USB device batches
        them. Returns after the run and its :data:`TAIL_FRAMES`, when ``stop`` is set, or
        when the disconnect fault fires.

        Parameters
        ----------
        write : callable
            Called with each chunk of bytes to send (a serial port's or a pty's ``write``).
        realtime : bool, optional
            Pace the frames at the device's sample rate (default); False sends them at once.
        stop : threading.Event, optional
            Set it to end the stream early (checked between frames).

        """
        f = self.faults
        rng = np.random.default_rng(f.seed)
        T = self.scene.sample_period_s
        start = time.monotonic()
        k = 0
        n = len(self.frames)
        while k < n and not (stop and stop.is_set()):
            due = n if not realtime else min(n, int((time.monotonic() - start) / T) + 1)
            chunk = []
            while k < due:
                if k == f.disconnect_at:
                    if chunk:
                        write(b"".join(chunk))
                    self.report.disconnected_after = k
                    return self.report
                if k == f.stall_at and f.stall_s > 0:
                    if chunk:
                        write(b"".join(chunk))
                        chunk = []
                    time.sleep(f.stall_s)
                    start += f.stall_s
                chunk.append(self._payload(k, rng))
                k += 1
            if chunk:
                write(b"".join(chunk))
            if realtime:
                time.sleep(max(0.0, start + k * T - time.monotonic()))
        return self.report

    @contextmanager
    def open_pty(self, realtime: bool = True) -> Iterator[str]:
        """Stream over a new pseudo-terminal in a thread; yields the path the host opens.

        Streaming starts when :meth:`start` is called (after the host opened the path).
        The emulator holds the master side; when the run ends (or the disconnect fault
        fires) it closes it, which the host sees as the device going away.

        Parameters
        ----------
        realtime : bool, optional
            Pace the frames at the device's sample rate (default); False streams as fast as the
            pty accepts them.

        """
        master, slave = os.openpty()
        tty.setraw(slave)  # raw bytes: no echo, no newline translation
        path = os.ttyname(slave)
        stop = threading.Event()
        done = threading.Event()

        def run() -> None:
            while not (self.started.wait(0.05) or stop.is_set()):
                pass
            try:
                self.stream(lambda data: _write_all(master, data), realtime, stop)
            except OSError:
                pass  # the host closed its side: nothing left to stream to
            finally:
                if self.faults.disconnect_at is not None:
                    os.close(master)
                done.set()

        thread = threading.Thread(target=run, name="hapfid-emulator", daemon=True)
        thread.start()
        try:
            yield path
        finally:
            stop.set()
            thread.join()
            if self.faults.disconnect_at is None:
                os.close(master)
            os.close(slave)


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]
