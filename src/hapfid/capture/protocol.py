"""The device link's binary frame protocol (``docs/protocol.md``) and its streaming parser.

Frame (little-endian)::

    offset size field
    0      2    sync 0xA5 0x5A
    2      1    type: 0x01 sample, 0x02 info
    3      1    payload length n (20 for a sample, 4..64 for info)
    4      n    payload
    4+n    2    CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) of bytes 2 .. 4+n-1

Sample payload (20 bytes): ``seq`` uint16 (wraps), ``timestamp_us`` uint32 (device clock,
wraps), ``position_m`` float32, ``force_command_N`` float32, ``force_exogenous_N`` float32,
``flags`` uint16 (bits 0-7, see :mod:`hapfid.capture.logs`). A sample frame is 26 bytes: 26 kB/s at
1 kHz, which needs at least 460800 baud 8N1 (921600 recommended) or native USB.

Info payload: ``sample_period_us`` uint32, then an ASCII firmware identifier (0-60 bytes).
The device sends it at start-up and about once a second, so a host that joins late learns
the rate and firmware.

The parser never reads lines: it scans each chunk for the sync word, checks type, length
and CRC, and on any failure moves one byte past the sync and scans again, so a valid frame
right after garbage or a torn frame is never lost. It counts every discarded byte, every
resync (run of discarded bytes), every CRC failure, and the frames lost from the sequence
numbers. :meth:`FrameParser.finish` ends the input: bytes held back for a frame that can no
longer complete (a corrupted length byte) are rescanned, so a valid frame behind them is kept.

Sequence anomalies
------------------
A frame that passes the CRC can still be wrong: a CRC-16 collision (1 in 65 536 corrupted
frames), a duplicate or a device reset. A frame *fits* after another when its sequence step is
1 or more (a gap) and, once a sample period is known (from an info frame, the period the host
expects from its scene, or else the device clock's last one-step tick), its timestamp step
agrees with the sequence step (within 1.5 periods, so a late tick fits, plus the 0.1 % clock
tolerance of the step's span; without any period: a step of at most
:data:`MAX_UNTIMED_GAP` with the clock moving on). A frame that continues the one before (one
step, its clock within half a period of one period on) is kept at once.
Any other frame *breaks* the sequence and is held, with the frames after it, until they decide
it (the rules, applied to the oldest held frame ``x`` and the first later frame ``y`` that fits
after ``x`` or after the last kept frame):

* ``x`` fits after the last kept frame and ``y`` after ``x``: ``x`` lies between them and is kept
  (a gap: ``dropped``, ``gaps``);
* ``y`` fits after the last kept frame (its clock within half a period, if ``x`` fits too) and
  ``x`` does not lie between them: ``x`` was an outlier (a collision) and is discarded
  (``seq_anomalies``);
* ``y`` fits after ``x`` only: ``x`` starts a new sequence; once :data:`RESYNC_CONFIRM` frames
  in a row confirm it the device restarted (``seq_resets``): the host's sequence and time go on
  by one sample and ``x`` is marked ``FLAG_SEQ_RESET``.

The run's first frame is held the same way (kept once a frame fits after it, discarded when
the frames after it agree with each other and not with it), so a collision at frame 0 is not
a restart. A byte-identical repeat is discarded as a duplicate (``duplicates``). At the end
of input (:meth:`FrameParser.finish`) and when more than :data:`MAX_HELD` frames are held, the
oldest held frame is kept if it fits after the last kept one, taken as a restart if at least
two frames continue it, and discarded otherwise. So no frame is ever passed on before the
frames after it could refute it, an intact frame is never discarded, and one frame never ends
a run; two faults within a few frames of each other can still be indistinguishable from a
genuine gap (a crafted frame that fits every neighbour is a genuine frame to any parser).
"""

from __future__ import annotations

import binascii
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from .logs import FLAG_GAP_BEFORE, FLAG_RESYNC_BEFORE, FLAG_SEQ_RESET, PERIOD_RTOL

__all__ = [
    "FRAME_INFO",
    "FRAME_SAMPLE",
    "INFO_MAX",
    "MAX_HELD",
    "MAX_UNTIMED_GAP",
    "RESYNC_CONFIRM",
    "SAMPLE_DTYPE",
    "SAMPLE_FRAME_BYTES",
    "SYNC",
    "FrameParser",
    "LinkStats",
    "crc16",
    "encode_info",
    "encode_samples",
    "run_rows",
]

SYNC = b"\xa5\x5a"
FRAME_SAMPLE = 0x01
FRAME_INFO = 0x02
INFO_MAX = 64
SAMPLE_PAYLOAD = 20
SAMPLE_FRAME_BYTES = 4 + SAMPLE_PAYLOAD + 2
#: Consecutive frames after a sequence jump that confirm a device restart (resync).
RESYNC_CONFIRM = 3
#: Largest sequence step accepted as lost frames while the sample period is unknown.
MAX_UNTIMED_GAP = 1000
#: Frames held at most before the oldest is decided without more evidence (bounds memory).
MAX_HELD = 64
#: One sample frame as laid out on the wire.
SAMPLE_DTYPE = np.dtype(
    [
        ("sync", "<u2"), ("type", "u1"), ("length", "u1"), ("seq", "<u2"),
        ("timestamp_us", "<u4"), ("position_m", "<f4"), ("force_command_N", "<f4"),
        ("force_exogenous_N", "<f4"), ("flags", "<u2"), ("crc", "<u2"),
    ]
)
assert SAMPLE_DTYPE.itemsize == SAMPLE_FRAME_BYTES


def crc16(data: bytes | memoryview) -> int:
    """CRC-16/CCITT-FALSE (``binascii.crc_hqx`` with initial value 0xFFFF).

    Parameters
    ----------
    data : bytes or memoryview
        The bytes covered by the checksum.

    """
    return binascii.crc_hqx(data, 0xFFFF)


def encode_samples(
    seq: np.ndarray,
    timestamp_us: np.ndarray,
    position_m: np.ndarray,
    force_command_N: np.ndarray,
    force_exogenous_N: np.ndarray,
    flags: np.ndarray,
) -> list[bytes]:
    """Encode samples as wire frames (one ``bytes`` per frame); integers wrap like a device's.

    Parameters
    ----------
    seq : ndarray of int
        Sequence numbers (wrap at the field width).
    timestamp_us : ndarray of int
        Device timestamps in microseconds (wrap at the field width).
    position_m : ndarray of float
        Measured position in m.
    force_command_N : ndarray of float
        Force the actuator applies, in N.
    force_exogenous_N : ndarray of float
        Exogenous (excitation) force, in N.
    flags : ndarray of int
        Per-sample flag bits (saturation, ...).

    """
    frames = np.zeros(len(seq), dtype=SAMPLE_DTYPE)
    frames["sync"] = int.from_bytes(SYNC, "little")
    frames["type"] = FRAME_SAMPLE
    frames["length"] = SAMPLE_PAYLOAD
    frames["seq"] = np.asarray(seq, dtype=np.int64) % 65536
    frames["timestamp_us"] = np.asarray(timestamp_us, dtype=np.int64) % 2**32
    frames["position_m"] = position_m
    frames["force_command_N"] = force_command_N
    frames["force_exogenous_N"] = force_exogenous_N
    frames["flags"] = flags
    raw = frames.tobytes()
    out = []
    for i in range(0, len(raw), SAMPLE_FRAME_BYTES):
        body = raw[i + 2 : i + SAMPLE_FRAME_BYTES - 2]
        out.append(SYNC + body + crc16(body).to_bytes(2, "little"))
    return out


def encode_info(sample_period_us: int, firmware: str) -> bytes:
    """Encode an info frame: the sample period and a firmware identifier.

    Parameters
    ----------
    sample_period_us : int
        The device's sample period in microseconds.
    firmware : str
        Firmware identifier (ASCII; cut to the frame's field width).

    """
    text = firmware.encode("ascii")[: INFO_MAX - 4]
    body = bytes([FRAME_INFO, 4 + len(text)]) + int(sample_period_us).to_bytes(4, "little") + text
    return SYNC + body + crc16(body).to_bytes(2, "little")


@dataclass
class LinkStats:
    """What the parser saw: good frames, discarded bytes, resyncs, CRC errors, lost frames.

    Attributes
    ----------
    frames : int
        Sample frames with a good CRC.
    info_frames : int
        Info frames with a good CRC.
    info_bytes : int
        Bytes of those info frames.
    bytes_received : int
        Every byte fed to the parser.
    bytes_skipped : int
        Bytes discarded while searching for a sync pattern (garbage, broken frames).
    resyncs : int
        Times the parser lost and regained frame alignment.
    crc_errors : int
        Frames discarded for a bad CRC.
    dropped : int
        Frames missing from the sequence numbers (lost on the link or by the device).
    gaps : int
        Places where the sequence numbers jumped (each covers one or more dropped frames).
    seq_anomalies : int
        Frames with a good CRC that did not fit the sequence and were discarded.
    duplicates : int
        Byte-identical repeats of the previous frame, discarded.
    seq_resets : int
        Device restarts of the sequence the parser resynchronised to.
    frames_after_run : int
        Frames kept by the parser but past the run's ``n_samples`` (the rest of the last
        chunk a recorder read: the device streams on), counted and not written
        (:func:`run_rows`).
    firmware : str or None
        Firmware identifier from the last info frame, None before the first one.
    sample_period_us : int or None
        Device sample period in microseconds from the last info frame.

    """

    frames: int = 0
    info_frames: int = 0
    info_bytes: int = 0
    bytes_received: int = 0
    bytes_skipped: int = 0
    resyncs: int = 0
    crc_errors: int = 0
    dropped: int = 0
    gaps: int = 0
    seq_anomalies: int = 0
    duplicates: int = 0
    seq_resets: int = 0
    frames_after_run: int = 0
    firmware: str | None = None
    sample_period_us: int | None = None

    def as_dict(self) -> dict[str, Any]:
        """Plain mapping (for metadata and summaries)."""
        return asdict(self)

    def unaccounted_bytes(self) -> int:
        """Received bytes that are in no frame kept, counted as a fault, nor discarded.

        Zero after :meth:`FrameParser.finish` when every byte is accounted for: in a kept
        frame, an info frame, a duplicate or an outlier frame, or among the skipped bytes
        (CRC errors included).
        """
        frames = self.frames + self.duplicates + self.seq_anomalies
        return (self.bytes_received - self.bytes_skipped - self.info_bytes
                - SAMPLE_FRAME_BYTES * frames)


def run_rows(cols: dict[str, np.ndarray], first_seq: int, n_samples: int,
             stats: LinkStats) -> dict[str, np.ndarray]:
    """The rows of ``cols`` within a run of ``n_samples`` from ``first_seq``; the rest counted.

    Parameters
    ----------
    cols : dict
        Columns as :meth:`FrameParser.feed` returns them.
    first_seq : int
        The host sequence number of the run's first frame.
    n_samples : int
        Sample periods in the run.
    stats : LinkStats
        Its ``frames_after_run`` counts the frames past the run.

    """
    keep = cols["seq"].astype(np.int64) - first_seq < n_samples
    stats.frames_after_run += int(keep.size - keep.sum())
    return cols if keep.all() else {k: v[keep] for k, v in cols.items()}


_ACCEPT, _DISCARD, _RESET, _WAIT = "accept", "discard", "reset", "wait"


@dataclass
class FrameParser:
    """Incremental parser: ``feed(chunk)`` returns the chunk's decided sample frames.

    Sequence numbers and timestamps are unwrapped across calls; ``stats`` accumulates. A frame
    that breaks the sequence is returned only once the frames after it decided it (see the
    module docstring), so a frame may come out of a later :meth:`feed` or of :meth:`finish`.

    Parameters
    ----------
    expected_period_us : int, optional
        The sample period the host expects (the scene's), used to check timestamps until an
        info frame announces the device's own.

    Attributes
    ----------
    stats : LinkStats
        Counters of what the parser has seen so far (updated by every :meth:`feed`).

    """

    expected_period_us: int | None = None
    stats: LinkStats = field(default_factory=LinkStats)
    _buf: bytearray = field(default_factory=bytearray)
    _skipping: bool = False
    _resync_pending: bool = False
    _last_seq: int | None = None
    _last_ts: int = 0
    _last_seq_full: int = 0
    _last_ts_full: int = 0
    _last_raw: bytes = b""
    _step_us: int | None = None
    _pending: list = field(default_factory=list)

    @property
    def holding(self) -> bool:
        """Whether frames are held until the frames after them decide them."""
        return bool(self._pending)

    def finish(self) -> dict[str, np.ndarray]:
        """End of input: rescan what was held back and decide every held frame; columns.

        Bytes waiting for a frame that can no longer complete are rescanned one byte on (a
        valid frame behind a corrupted length byte is kept). A held frame whose clock agrees
        with its gap from the last kept frame (to half a period; any clock for a one-step
        frame) is kept, as are two or more frames of a new sequence (a restart); any other is
        discarded and counted (``seq_anomalies``).
        """
        return self.feed(b"", final=True)

    def feed(self, chunk: bytes, final: bool = False) -> dict[str, np.ndarray]:
        """Parse ``chunk`` (with whatever was left over) into capture columns.

        Parameters
        ----------
        chunk : bytes
            Bytes as read from the link, cut anywhere (frames may span chunks).
        final : bool
            No more bytes will come (see :meth:`finish`).

        Returns
        -------
        dict
            :data:`hapfid.capture.logs.COLUMNS` arrays of the sample frames decided so far, in
            order; ``time_s`` is the device timestamp relative to the run's first frame.

        """
        self.stats.bytes_received += len(chunk)
        buf = self._buf
        buf += chunk
        starts, resync_before, infos, pos = self._scan(buf, final)
        raw = b"".join(buf[s : s + SAMPLE_FRAME_BYTES] for s in starts)
        frames = np.frombuffer(raw, dtype=SAMPLE_DTYPE)
        resync = np.array(resync_before, dtype=bool)
        del buf[:pos]
        parts: list[dict[str, np.ndarray]] = []
        done = 0
        for at, payload in infos:  # an info frame counts from where it came in the stream
            parts += self._sequence(frames[done:at], resync[done:at])
            self._info(payload)
            done = at
        parts += self._sequence(frames[done:], resync[done:])
        if final:
            self._decide(parts, final=True)
        if not parts:
            return self._accept(frames[:0], np.zeros(0, np.int64), np.zeros(0, np.int64),
                                np.zeros(0, bool), np.zeros(0, np.uint16))
        return parts[0] if len(parts) == 1 else {
            k: np.concatenate([p[k] for p in parts]) for k in parts[0]}

    def _scan(self, buf: bytearray, final: bool) -> tuple[list[int], list[bool], list, int]:
        """Where the valid frames in ``buf`` are, and how many bytes were consumed.

        Returns the sample frames' offsets, their resync flags, the info frames (as ``(sample
        frames before it, payload)``) and the bytes consumed.
        """
        starts: list[int] = []
        resync_before: list[bool] = []
        infos: list[tuple[int, bytes]] = []
        pos, n = 0, len(buf)
        while True:
            cand = buf.find(SYNC, pos)
            if cand < 0:
                # Keep a trailing 0xA5 (maybe half a sync word); the rest is garbage.
                keep = n - 1 if n > pos and buf[n - 1] == SYNC[0] and not final else n
                self._skip(keep - pos)
                return starts, resync_before, infos, keep
            if cand > pos:
                self._skip(cand - pos)
            if cand + 4 > n and not final:
                return starts, resync_before, infos, cand
            kind, length = (buf[cand + 2], buf[cand + 3]) if cand + 4 <= n else (0, 0)
            valid_header = (kind == FRAME_SAMPLE and length == SAMPLE_PAYLOAD) or (
                kind == FRAME_INFO and 4 <= length <= INFO_MAX
            )
            end = cand + 4 + length + 2
            if valid_header and end > n and not final:
                return starts, resync_before, infos, cand
            if not valid_header or end > n:  # (at the end: a frame that can never complete)
                self._skip(1)
                pos = cand + 1
                continue
            body = buf[cand + 2 : end - 2]
            if crc16(body) != int.from_bytes(buf[end - 2 : end], "little"):
                self.stats.crc_errors += 1
                self._skip(1)
                pos = cand + 1
                continue
            self._skipping = False
            if kind == FRAME_SAMPLE:
                starts.append(cand)
                resync_before.append(self._resync_pending)
                self._resync_pending = False
            else:
                infos.append((len(starts), bytes(body[2:])))
                self.stats.info_bytes += end - cand
            pos = end

    def _skip(self, count: int) -> None:
        if count <= 0:
            return
        if not self._skipping:
            self.stats.resyncs += 1
            self._skipping = True
        self._resync_pending = True
        self.stats.bytes_skipped += count

    def _info(self, payload: bytes) -> None:
        self.stats.info_frames += 1
        self.stats.sample_period_us = int.from_bytes(payload[:4], "little")
        self.stats.firmware = payload[4:].decode("ascii", errors="replace")

    # --- sequence -------------------------------------------------------------------------
    @property
    def _period_us(self) -> int | None:
        """The period timestamps are checked against.

        The device's (info frame), else the expected one, else the clock's last one-step tick.
        """
        return self.stats.sample_period_us or self.expected_period_us or self._step_us

    def _fits(self, step: Any, dts: Any, tight: bool = False) -> Any:
        """Whether frames with these steps (from the frame before) can follow it.

        Steps are arrays or plain integers. The clock must agree with the step within 1.5
        periods (a late tick) plus the clock tolerance of the span (:data:`PERIOD_RTOL`);
        ``tight``: within half a period, for a decision no later frame confirms.
        """
        ok = (step >= 1) & (step < 32768)
        period = self._period_us
        if period:
            slack = period / 2 if tight else period * (1.5 + PERIOD_RTOL * step)
            return ok & (abs(dts - step * period) <= slack)
        return ok & (step <= MAX_UNTIMED_GAP) & (dts > 0) & (dts < 2**31)  # the clock goes on

    def _continues(self, step: Any, dts: Any) -> Any:
        """Whether frames continue the frame before: one step, its clock half a period on."""
        period = self._period_us
        if period:
            return (step == 1) & (abs(dts - period) <= period / 2)
        return (step == 1) & (dts > 0) & (dts < 2**31)

    def _fits_one(self, a: tuple[int, int] | None, b: tuple[int, int],
                  tight: bool = False) -> bool:
        """Whether a frame ``b`` can follow ``a`` (``(seq, timestamp_us)`` pairs)."""
        if a is None:
            return False
        return bool(self._fits((b[0] - a[0]) % 65536, (b[1] - a[1]) % 2**32, tight))

    def _continues_one(self, a: tuple[int, int], b: tuple[int, int]) -> bool:
        return bool(self._continues((b[0] - a[0]) % 65536, (b[1] - a[1]) % 2**32))

    def _sequence(self, frames: np.ndarray, resync: np.ndarray) -> list[dict[str, np.ndarray]]:
        """Columns of the frames decided: runs that continue at once, the rest one by one."""
        parts: list[dict[str, np.ndarray]] = []
        i = 0
        while i < frames.size:
            run = self._run_length(frames[i:]) if not self._pending else 0
            if run:
                steps, dts = self._steps(frames[i : i + run])
                parts.append(self._accept(frames[i : i + run], steps, dts, resync[i : i + run],
                                          np.zeros(run, np.uint16)))
                i += run
                continue
            self._hold(frames[i], bool(resync[i]), parts)
            i += 1
        return parts

    def _steps(self, frames: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        steps = np.diff(frames["seq"].astype(np.int64), prepend=self._last_seq) % 65536
        dts = np.diff(frames["timestamp_us"].astype(np.int64), prepend=self._last_ts) % 2**32
        return steps, dts

    def _run_length(self, frames: np.ndarray) -> int:
        """How many leading frames are decided at once.

        Each continues the frame before by one step, or fits after it with the next frame
        fitting after it (a gap).
        """
        if self._last_seq is None:
            return 0
        steps, dts = self._steps(frames)
        fits = self._fits(steps, dts)
        ok = self._continues(steps, dts) | (fits & np.r_[fits[1:], False])
        return int(np.argmin(ok)) if not ok.all() else frames.size

    def _hold(self, frame: np.void, resync: bool, parts: list) -> None:
        """Hold a frame that breaks the sequence (or follows one) and decide what it can."""
        before = self._pending[-1][0].tobytes() if self._pending else self._last_raw
        if frame.tobytes() == before:
            self.stats.duplicates += 1
            return
        self._pending.append((frame.copy(), resync))
        self._decide(parts, final=False)

    def _decide(self, parts: list, final: bool) -> None:
        """Decide held frames, oldest first, while the frames after them allow it."""
        while self._pending:
            verdict = self._verdict(final)
            if verdict == _WAIT:
                return
            frame, resync = self._pending.pop(0)
            if verdict == _DISCARD:
                self.stats.seq_anomalies += 1
                continue
            parts.append(self._accept_one(frame, resync, reset=verdict == _RESET))

    def _verdict(self, final: bool) -> str:
        """What the held frames say of the oldest one, ``x`` (the module docstring's rules)."""
        held = [(int(f["seq"]), int(f["timestamp_us"])) for f, _ in self._pending]
        last = None if self._last_seq is None else (self._last_seq, self._last_ts)
        if last is None and not self._period_us:  # the clock's tick from the held frames
            ticks = [b[1] - a[1] for a, b in zip(held, held[1:], strict=False)
                     if (b[0] - a[0]) % 65536 == 1 and 0 < (b[1] - a[1]) % 2**32 < 2**31]
            self._step_us = ticks[0] % 2**32 if ticks else None
        x = held[0]
        if last is not None and self._continues_one(last, x):
            return _ACCEPT  # x continues the sequence: nothing to decide
        if last is None:
            return self._verdict_at_start(held, final)
        x_fits = self._fits_one(last, x)
        for y in held[1:]:
            y_after_x = self._fits_one(x, y)
            if y_after_x and x_fits:
                return _ACCEPT  # x lies between the frame before and the one after
            # y continues what x breaks (by its clock, if x fits as well): x is an outlier
            if self._fits_one(last, y, tight=x_fits) or self._fits_one(last, y) and not x_fits:
                return _DISCARD
            if y_after_x:  # x starts a new sequence: a device restart, once confirmed
                return _RESET if self._chain(held) >= RESYNC_CONFIRM else _WAIT
            # y fits neither: an outlier itself, decided once x is
        if not (final or len(held) > MAX_HELD):
            return _WAIT
        if self._fits_one(last, x, tight=(x[0] - last[0]) % 65536 != 1):
            return _ACCEPT  # nothing after x refutes it, and its clock agrees with a gap
        return _RESET if self._chain(held) >= 2 else _DISCARD

    def _verdict_at_start(self, held: list[tuple[int, int]], final: bool) -> str:
        """Decide the run's first frame ``x`` by the first later frame ``y`` that relates.

        ``x`` is kept once ``y`` fits after it (the clock within half a period), or once ``y``
        and the frame after it agree and that frame fits after ``x`` too (the earlier of two
        is kept); it is discarded once they agree without it.
        """
        if not self._period_us and len(held) < RESYNC_CONFIRM and not final:
            return _WAIT  # no clock known yet: wait for its tick
        x = held[0]
        for j in range(1, len(held)):
            y, z = held[j], held[j + 1] if j + 1 < len(held) else None
            if self._fits_one(x, y, tight=True):
                return _ACCEPT
            if z is not None and self._fits_one(y, z, tight=True):
                return _ACCEPT if self._fits_one(x, z, tight=True) else _DISCARD
        if final or len(held) > MAX_HELD:
            return _ACCEPT if len(held) == 1 else _DISCARD
        return _WAIT

    def _chain(self, held: list[tuple[int, int]]) -> int:
        """Frames in a row (outliers skipped) that continue the first held frame."""
        count, head = 1, held[0]
        for frame in held[1:]:
            if self._fits_one(head, frame):
                count, head = count + 1, frame
        return count

    def _accept_one(self, frame: np.void, resync: bool, reset: bool) -> dict[str, np.ndarray]:
        """Columns of one decided frame; the run's first one starts it at time 0."""
        one = frame.reshape(1)
        extra = np.zeros(1, np.uint16)
        if self._last_seq is None or reset:
            period = self._period_us or 0
            if self._last_seq is None:  # the run's first frame: its own seq, time 0
                self._last_seq_full, self._last_ts_full = int(frame["seq"]) - 1, -period
            else:  # a restart: continue the host's sequence and time by one sample
                self.stats.seq_resets += 1
                extra[0] = FLAG_SEQ_RESET | FLAG_RESYNC_BEFORE
            self._last_seq = (int(frame["seq"]) - 1) % 65536
            self._last_ts = (int(frame["timestamp_us"]) - period) % 2**32
        steps, dts = self._steps(one)
        return self._accept(one, steps, dts, np.array([resync]), extra)

    def _accept(self, frames: np.ndarray, steps: np.ndarray, dts: np.ndarray,
                resync: np.ndarray, extra: np.ndarray) -> dict[str, np.ndarray]:
        """Columns of frames that continue the sequence with these steps."""
        flags = frames["flags"].astype(np.uint16) | extra
        if frames.size:
            seq = self._last_seq_full + np.cumsum(steps)
            ts = self._last_ts_full + np.cumsum(dts)
            gap = steps != 1
            if not gap.all() and dts[~gap][-1]:
                self._step_us = int(dts[~gap][-1])  # the clock's step, until a period is known
            self.stats.gaps += int(gap.sum())
            self.stats.dropped += int((steps[gap] - 1).clip(min=0).sum())
            flags[gap] |= FLAG_GAP_BEFORE
            self._last_seq = int(frames["seq"][-1])
            self._last_ts = int(frames["timestamp_us"][-1])
            self._last_seq_full, self._last_ts_full = int(seq[-1]), int(ts[-1])
            self._last_raw = frames[-1].tobytes()
        else:
            seq = ts = np.zeros(0, dtype=np.int64)
        flags[resync] |= FLAG_RESYNC_BEFORE
        self.stats.frames += frames.size
        return {
            "time_s": ts * 1e-6,
            "seq": seq.astype(np.uint32),
            "position_m": frames["position_m"].astype(np.float64),
            "force_exogenous_N": frames["force_exogenous_N"].astype(np.float64),
            "force_command_N": frames["force_command_N"].astype(np.float64),
            "flags": flags,
        }
