"""Frame streams with valid-CRC sequence jumps: what the parser keeps, per category (issue 29).

Each stream is a device run of sample frames whose payloads name their frame (``position_m``
and ``force_exogenous_N`` hold the frame index), so every kept row is traced back to the frame
it came from. Faults, kept at least :data:`SPACING` frames apart, are frames with a valid CRC
and a wrong sequence number (replacing a frame, with or without the clock moved to agree, or
inserted between two), runs of dropped frames, CRC errors, duplicates, garbage and device
restarts; the first info frame comes anywhere, so jumps land before it too. A stream is parsed
in random chunks, by a parser that knows the scene's period (as ``record_run``'s does) or by a
bare one, and judged:

* ``clear`` -- exactly the intact frames kept, in order, each with its true host sequence
  number, and the counts right (anomalies, resets, duplicates, CRC errors, dropped frames,
  every byte accounted for);
* ``silent_wrong`` -- a row that is no intact frame, a wrong order or sequence number, or a
  count off;
* ``data_lost`` -- an intact frame missing (counted beside the other outcome);
* ``crash_or_hang`` -- an exception, or more than :data:`BUDGET_S` for one stream (60 s for
  a 100 000-frame run, traced).

Run the full campaign (and against another tree, for the before column)::

    HAPFID_BENCHMARK_SNAPSHOT=1 nice python -m benchmarks.frame_jumps --streams 10000
    PYTHONPATH=/tmp/before/src:. python -m benchmarks.frame_jumps --streams 4000 --label before

The "every offset" row runs a 200-frame run with one jump at each offset (the first info frame
before frame 60) for five jumps, with the clock unmoved (a bare parser) and moved (a parser that
knows the period); its time and memory columns are left empty (the categories above measure
them). Memory is the peak of ``tracemalloc`` while one stream is parsed (every 25th stream).

The test suite runs a seeded slice (:func:`run_category`) and every jump offset of one stream
(:func:`every_offset`).
"""

from __future__ import annotations

import argparse
import inspect
import signal
import time
import tracemalloc
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from benchmarks._common import write_csv
from hapfid.capture.protocol import FrameParser, crc16, encode_info, encode_samples

ROOT = Path(__file__).resolve().parents[1]
PERIOD_US = 1000
#: Fewest frames between two faults (two faults closer than a decision window can be
#: indistinguishable from a genuine gap; the parser's docstring says why).
SPACING = 10
#: Longest time one stream may take before it counts as a hang.
BUDGET_S = 10.0
CATEGORIES = ("jump", "jump, clock moved", "inserted jump", "before the info frame", "mixed")
OUTCOMES = ("clear", "unclear", "silent_wrong", "data_lost", "crash_or_hang")


@dataclass
class Stream:
    """One stream's bytes and what a correct parser makes of it."""

    data: bytes
    intact: list[int] = field(default_factory=list)  # frame indices sent intact, in order
    host_seq: dict[int, int] = field(default_factory=dict)  # frame index -> true host seq
    counts: Counter = field(default_factory=Counter)


def _jump(rng: np.random.Generator) -> int:
    """A sequence jump: small, large or anywhere in the 16-bit range, either way."""
    size = int(rng.choice([rng.integers(1, 4), rng.integers(4, 1001), rng.integers(1, 65536)]))
    return size if rng.random() < 0.7 else -size


def _frame(seq: int, ts: int, ident: float) -> bytes:
    return encode_samples(np.array([seq]), np.array([ts]), np.array([ident]), np.zeros(1),
                          np.array([ident]), np.zeros(1, np.uint16))[0]


def _collide(frame: bytes, jump: int, clock: bool) -> bytes:
    """The frame with its seq moved by ``jump`` (and its clock, if ``clock``), CRC valid."""
    seq = (int.from_bytes(frame[4:6], "little") + jump) % 65536
    ts = int.from_bytes(frame[6:10], "little")
    if clock:
        ts = (ts + jump * PERIOD_US) % 2**32
    body = frame[2:4] + seq.to_bytes(2, "little") + ts.to_bytes(4, "little") + frame[10:-2]
    return b"\xa5\x5a" + body + crc16(body).to_bytes(2, "little")


def _plan(rng: np.random.Generator, category: str, n: int) -> dict[int, str]:
    """Fault kind per frame index, at least SPACING apart."""
    if category == "mixed":
        kinds = ["jump", "jump_clock", "insert", "drops", "crc", "duplicate", "garbage",
                 "reset"]
        count = int(rng.integers(1, n // (2 * SPACING)))
    else:
        kinds = {"jump": ["jump"], "jump, clock moved": ["jump_clock"],
                 "inserted jump": ["insert"],
                 "before the info frame": ["jump", "jump_clock", "insert"]}[category]
        count = int(rng.integers(1, 4))
    # Faults end SPACING frames before the stream does: the end of input decides a frame
    # with nothing after it, and a recorder never ends a run on a held frame.
    at = np.sort(rng.choice(np.arange(0, n - 2 * SPACING, SPACING), size=count, replace=False))
    at = at + rng.integers(0, 3, size=count)  # (with a run of up to 3 drops: 4 clean frames)
    return {int(k): str(rng.choice(kinds)) for k in at}


def make_stream(rng: np.random.Generator, category: str, n: int = 300,
                plan: dict[int, str] | None = None, info_at: int | None = None,
                jump: int | None = None) -> Stream:
    """A device run of ``n`` frames with the faults of ``category`` (or of ``plan``)."""
    plan = _plan(rng, category, n) if plan is None else plan
    if info_at is None:
        first = min(plan) if plan else 0
        info_at = (int(rng.integers(first + 1, n)) if category == "before the info frame"
                   else int(rng.integers(0, min(n, 20))))
    seq, ts = int(rng.integers(0, 65536)), int(rng.integers(0, 2**32))
    out, st = [], Stream(b"")
    host = last_seq = None
    dropping = 0
    for k in range(n):
        kind = plan.get(k)
        if k == info_at:
            out.append(encode_info(PERIOD_US, "fuzz"))
        # A restart (a fresh origin, far from going on); one frame before it could as well be
        # a collision, so a run restarts only after SPACING frames.
        if kind == "reset" and k >= SPACING:
            seq = 0 if (-seq) % 65536 > 2000 else 30000
            ts = int(rng.integers(0, 2**32))
        else:
            seq, ts = (seq + 1) % 65536, (ts + PERIOD_US) % 2**32
            kind = None if kind == "reset" else kind
        frame = _frame(seq, ts, float(k))
        dropping = int(rng.integers(1, 4)) if kind == "drops" else dropping
        if dropping:  # a run of lost frames
            dropping -= 1
            continue
        if kind == "crc":
            out.append(frame[:12] + bytes([frame[12] ^ 0x5A]) + frame[13:])
            st.counts["crc_errors"] += 1
            continue
        if kind in ("jump", "jump_clock"):
            size = jump or _jump(rng)
            # (the run's first frame moved back with its clock is a genuine frame before a
            # gap, one step on the next frame: a parser can only keep the earlier of two)
            size = max(2, abs(size)) if kind == "jump_clock" and host is None else size
            out.append(_collide(frame, size, kind == "jump_clock"))
            st.counts["seq_anomalies"] += 1
            continue
        if kind == "garbage":
            out.append(rng.integers(0, 256, int(rng.integers(1, 40)), np.uint8).tobytes()
                       .replace(b"\xa5", b"\x00"))
        out.append(frame)
        step = 1 if host is None or kind == "reset" else (seq - last_seq) % 65536
        host = int(seq) if host is None else host + step
        last_seq = seq
        st.intact.append(k)
        st.host_seq[k] = host
        st.counts["seq_resets"] += kind == "reset"
        if kind == "duplicate":
            out.append(frame)
            st.counts["duplicates"] += 1
        if kind == "insert":  # a valid-CRC frame of another sequence slipped in after it
            size, clock = jump or _jump(rng), rng.random() < 0.5
            # (one step on with its clock one period on is the next frame to any parser)
            size, clock = (size, clock) if (size, clock) != (1, True) else (2, True)
            out.append(_collide(_frame(seq, ts, -1.0 - k), size, clock))
            st.counts["seq_anomalies"] += 1
    steps = np.diff([st.host_seq[k] for k in st.intact])
    st.counts["dropped"] = int((steps - 1).sum()) if steps.size else 0
    st.data = b"".join(out)
    return st


def _parser(knows_period: bool) -> FrameParser:
    """A parser that expects the scene's period, where this tree's parser takes one."""
    takes = "expected_period_us" in inspect.signature(FrameParser).parameters
    return FrameParser(expected_period_us=PERIOD_US) if knows_period and takes else FrameParser()


def judge(st: Stream, rng: np.random.Generator, knows_period: bool) -> Counter:
    """Parse one stream in random chunks; its outcomes (a Counter of :data:`OUTCOMES`)."""
    parser = _parser(knows_period)
    parts, pos = [], 0
    while pos < len(st.data):
        step = int(rng.integers(1, 900))
        parts.append(parser.feed(st.data[pos : pos + step]))
        pos += step
    parts.append(parser.finish())
    ident = np.concatenate([p["force_exogenous_N"] for p in parts])
    seq = np.concatenate([p["seq"] for p in parts]).astype(np.int64)
    kept = [int(v) if v >= 0 and v == int(v) else None for v in ident]
    intact = set(st.intact)
    lost = len(intact - {k for k in kept if k is not None})
    s = parser.stats
    wrong = (len(kept) != len(st.intact) - lost or kept != sorted(k for k in kept if k in intact)
             or any(st.host_seq[k] != q for k, q in zip(kept, seq.tolist(), strict=True)))
    counts = {name: getattr(s, name) for name in
              ("seq_anomalies", "seq_resets", "duplicates", "crc_errors", "dropped")}
    wrong = wrong or any(counts[name] != st.counts[name] for name in counts)
    if hasattr(s, "unaccounted_bytes"):
        wrong = wrong or s.unaccounted_bytes() != 0
    out = Counter(data_lost=int(lost > 0))
    out["silent_wrong" if wrong else ("clear" if not lost else "unclear")] += 1
    return out


class _HangError(Exception):
    """A stream took longer than BUDGET_S."""


def _alarm(signum, frame):  # noqa: ANN001, ARG001 - signal handler
    raise _HangError()


def run_category(category: str, streams: int, seed: int = 29, n: int = 300,
                 measure: int = 0, budget_s: float = BUDGET_S) -> dict:
    """Outcomes of ``streams`` seeded streams of one category (half with a known period).

    ``measure``: trace the memory of every ``measure``-th stream (``tracemalloc`` slows the
    parse several times over, so the time column is of the untraced streams).
    """
    rng = np.random.default_rng([seed, CATEGORIES.index(category)])
    out, times, peaks = Counter(), [], []
    signal.signal(signal.SIGALRM, _alarm)
    for i in range(streams):
        out["cases"] += 1
        st = make_stream(rng, category, n)
        traced = bool(measure) and i % measure == 0
        if traced:
            tracemalloc.start()
        start = time.perf_counter()
        signal.setitimer(signal.ITIMER_REAL, budget_s)
        try:
            out.update(judge(st, rng, knows_period=i % 2 == 0))
        except (_HangError, Exception):  # noqa: BLE001 - any failure is an outcome
            out["crash_or_hang"] += 1
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
            if traced:
                peaks.append(tracemalloc.get_traced_memory()[1])
                tracemalloc.stop()
            else:
                times.append(time.perf_counter() - start)
    result = {k: out.get(k, 0) for k in ("cases", *OUTCOMES)}
    result["max_s"] = max(times, default=0.0)
    if measure:
        result["max_peak_MB"] = max(peaks) / 1e6
    return result


def every_offset(n: int = 60, info_at: int = 20, jump: int = 900, clock: bool = False,
                 knows_period: bool = False, kind: str | None = None) -> Counter:
    """One valid-CRC jump at each offset of a run of ``n`` frames in turn.

    Offsets before the info frame included; the device streams on for SPACING frames after.
    """
    rng = np.random.default_rng(n)
    kind = kind or ("jump_clock" if clock else "jump")
    out = Counter()
    for k in range(n):
        st = make_stream(rng, "jump", n + SPACING, plan={k: kind}, info_at=info_at, jump=jump)
        out.update(judge(st, rng, knows_period))
    return out


#: Emulator runs (faults on a run's ends, a restart), by fault name: the Faults fields.
EMULATOR_CASES = {
    "drop last": {"drops": (999,)}, "drop last 3": {"drops": (997, 998, 999)},
    "crc last": {"crc_errors": (999,)}, "collide last": {"collisions": (999,)},
    "duplicate last": {"duplicates": (999,)}, "reset at 998": {"reset_at": 998},
    "reset at 500": {"reset_at": 500}, "collide at 0": {"collisions": (0,)},
    "collide at 0 and 500": {"collisions": (0, 500)},
}


def run_emulator(n: int = 1000) -> dict:
    """Runs recorded over a real pty from the device emulator, one per fault of
    :data:`EMULATOR_CASES`: clear when complete with every frame sent intact, no restart
    invented, no ``.partial`` left."""
    import tempfile

    import hapfid
    from hapfid.capture.emulator import DeviceEmulator, Faults
    from hapfid.capture.link import capture_record, open_port, record_run

    scene = hapfid.load_scene(ROOT / "config" / "scenes" / "fig07_spring_damper_delay.yaml"
                              ).variant("fig07_spring_damper_delay-td05ms")
    out = Counter()
    for fields in EMULATOR_CASES.values():
        out["cases"] += 1
        emulator = DeviceEmulator(scene, n * scene.sample_period_s, seed=4,
                                  faults=Faults(**fields))
        with tempfile.TemporaryDirectory() as tmp, emulator.open_pty(realtime=False) as tty:
            port, low = open_port(tty)
            record = capture_record(scene, port=tty, low_latency=low, baudrate=921600,
                                    run="dev0", emulator=True)
            emulator.start()
            try:
                result = record_run(port, Path(tmp) / "dev0.parquet", record, n,
                                    silent_timeout_s=0.5)
            except hapfid.HapfidError:
                out["unclear"] += 1  # a .partial and "device silent" or "gone"
                continue
            finally:
                port.close()
            cap = hapfid.read_capture(result.path, allow_gaps=True)
        sent = [k for k in emulator.report.sent_seq if k < n]
        kept = cap.column("force_exogenous_N").tolist()
        truth = emulator.capture.column("force_exogenous_N").astype(np.float32).tolist()
        lost = len(set(truth[k] for k in sent) - set(kept))
        resets = result.stats.seq_resets != ("reset_at" in fields)
        out["data_lost"] += lost > 0
        out["silent_wrong" if resets or len(kept) > len(sent) + 1 else
            "clear" if not lost else "unclear"] += 1
    return {k: out.get(k, 0) for k in ("cases", *OUTCOMES)}


def main(argv: list[str] | None = None) -> int:
    """Run every category; write ``results/benchmarks/frame_jumps_{label}.csv``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--streams", type=int, default=10_000, help="streams in all")
    parser.add_argument("--label", default="after")
    parser.add_argument("--out", default=str(ROOT / "results" / "benchmarks"))
    args = parser.parse_args(argv)
    rows = []
    per = max(1, args.streams // len(CATEGORIES))
    for category in CATEGORIES:
        rows.append({"category": category, **run_category(category, per, measure=25)})
    # 100 s at 1 kHz, twice (the second traced): the work stays per frame
    rows.append({"category": "mixed, 100 000-frame runs",
                 **run_category("mixed", 2, n=100_000, measure=2, budget_s=60.0)})
    offsets = Counter()
    for jump in (900, 2, 3, -1, 20_000):
        for clock in (False, True):
            offsets.update(every_offset(200, 60, jump, clock, knows_period=clock))
    cases = 200 * 5 * 2
    rows.append({"category": "every offset", "cases": cases,
                 **{k: offsets.get(k, 0) for k in OUTCOMES},
                 "max_s": "", "max_peak_MB": ""})
    rows.append({"category": "emulator over a pty", **run_emulator(), "max_s": "",
                 "max_peak_MB": ""})
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / f"frame_jumps_{args.label}.csv", rows)
    print("| category | streams | clear | unclear | silent wrong | data lost | crash or hang | "
          "max s per stream | max peak MB |")
    for r in rows:
        print("| " + " | ".join(str(r[k]) if not isinstance(r[k], float) else f"{r[k]:.3g}"
                                for k in r) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
