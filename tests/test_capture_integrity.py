"""Device data you can trust: anomalies resynchronise, journals lose nothing, captures bound."""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
import time
import warnings

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from conftest import ROOT

import hapfid
from hapfid import Scene
from hapfid.capture.logs import (
    FLAG_SEQ_RESET,
    PARTIAL_SUFFIX,
    CaptureWriter,
    finalize_partial,
    read_capture,
    wire_journal_path,
)
from hapfid.capture.protocol import FrameParser, encode_info, encode_samples
from hapfid.exceptions import CaptureError, JournalWarning
from hapfid.provenance import PARQUET_KEY

N = 3000


def _frames(n=N, start=0, ts0=0):
    k = np.arange(n)
    return encode_samples(k + start, (k + start) * 1000 + ts0, np.sin(k * 1e-2),
                          np.zeros(n), np.cos(k * 1e-2), np.zeros(n, np.uint16))


def _parse(frames, chunk=997):
    data = encode_info(1000, "test") + b"".join(frames)
    parser = FrameParser()
    parts = [parser.feed(data[i : i + chunk]) for i in range(0, len(data), chunk)]
    parts.append(parser.finish())
    cols = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    return cols, parser.stats


def _collide(frame, seq):
    """A frame that passes the CRC but carries a wrong sequence number (a CRC collision)."""
    raw = np.frombuffer(frame, dtype=[("h", "u1", 4), ("seq", "<u2"), ("rest", "u1", 20)]).copy()
    raw["seq"] = seq
    body = raw.tobytes()[2:-2]
    from hapfid.capture.protocol import crc16

    return raw.tobytes()[:-2] + crc16(body).to_bytes(2, "little")


def test_a_colliding_frame_is_discarded_not_the_end_of_the_run():
    frames = _frames()
    frames[1000] = _collide(frames[1000], 40000)
    cols, stats = _parse(frames)
    assert len(cols["seq"]) == N - 1
    assert stats.seq_anomalies == 1 and stats.dropped == 1 and stats.gaps == 1
    assert np.all(np.diff(cols["seq"].astype(np.int64)) >= 1)


def test_a_duplicated_frame_is_dropped_and_the_capture_readable(tmp_path):
    frames = _frames()
    frames.insert(500, frames[499])
    cols, stats = _parse(frames)
    assert stats.duplicates == 1 and stats.dropped == 0
    np.testing.assert_array_equal(cols["seq"], np.arange(N))


def test_a_device_reset_resynchronises():
    frames = _frames(1500) + _frames(1500, start=0, ts0=0)  # the device restarts at seq 0
    cols, stats = _parse(frames)
    assert stats.seq_resets == 1 and len(cols["seq"]) == N
    np.testing.assert_array_equal(cols["seq"], np.arange(N))
    np.testing.assert_allclose(np.diff(cols["time_s"]), 1e-3)
    assert cols["flags"][1500] & FLAG_SEQ_RESET


def test_a_valid_frame_behind_a_corrupted_length_byte_is_kept_at_end_of_input():
    frames = _frames(10)
    torn = bytearray(frames[8][:4])
    torn[2], torn[3] = 0x02, 64  # an info header that waits for 70 bytes
    cols, stats = _parse([*frames[:8], bytes(torn), frames[9]])
    assert list(cols["seq"][-2:]) == [7, 9]


# --- journals ---------------------------------------------------------------------------------
SCENE_FILE = ROOT / "config" / "scenes" / "fig07_spring_damper_delay.yaml"
_RECORDER = """
import sys
import hapfid
from hapfid.capture.emulator import DeviceEmulator
from hapfid.capture.link import capture_record, open_port, record_run
scene = hapfid.load_scene(sys.argv[1]).variant("fig07_spring_damper_delay-td05ms")
emulator = DeviceEmulator(scene, 6.0, seed=3)
with emulator.open_pty() as tty:
    port, low = open_port(tty)
    record = capture_record(scene, port=tty, low_latency=low, baudrate=921600, run="dev0",
                            emulator=True)
    emulator.start()
    record_run(port, sys.argv[2], record, 6000)
"""


@pytest.mark.parametrize("after_frames", [300, 2200])
def test_kill_9_loses_nothing_the_host_had_read(tmp_path, after_frames):
    path = tmp_path / "dev0.parquet"
    partial = path.with_name(path.name + PARTIAL_SUFFIX)
    wire = wire_journal_path(partial)
    proc = subprocess.Popen([sys.executable, "-c", _RECORDER, str(SCENE_FILE), str(path)])
    try:
        deadline = time.monotonic() + 60
        while not (wire.exists() and wire.stat().st_size >= after_frames * 26):
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.01)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    finally:
        if proc.poll() is None:
            proc.kill()
    received = wire.stat().st_size
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        cap = read_capture(partial)
    journal = cap.info["journal"]
    # Every complete frame the host had received is in the capture, in order, with its values.
    np.testing.assert_array_equal(cap.column("seq"), np.arange(len(cap)))
    from hapfid.capture.emulator import EMULATOR_FIRMWARE

    info_bytes = journal["link"]["info_frames"] * len(encode_info(1000, EMULATOR_FIRMWARE))
    assert len(cap) == (received - info_bytes) // 26
    assert len(cap) >= journal["frames_journal_rows"]
    scene = hapfid.load_scene(SCENE_FILE).variant("fig07_spring_damper_delay-td05ms")
    sim = hapfid.simulate(scene, 6.0, seed=3)
    np.testing.assert_array_equal(
        cap.column("position_m"), sim.column("position_m")[: len(cap)].astype(np.float32))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", JournalWarning)
        final = finalize_partial(partial)
    assert not partial.exists() and not wire.exists()
    assert len(read_capture(final)) == len(cap)


def _journal(tmp_path, batches=4, rows=250):
    scene = hapfid.load_scene(SCENE_FILE).variant("fig07_spring_damper_delay-td05ms")
    capture = hapfid.simulate(scene, batches * rows * scene.sample_period_s, seed=1)
    path = tmp_path / "run.parquet"
    w = CaptureWriter(path, capture.metadata, flush_interval_s=1e9)
    for i in range(batches):
        w.append({c: capture.column(c)[i * rows : (i + 1) * rows] for c in capture.data})
        w.flush()
    w.close(finalize=False)
    return w.partial


def test_a_corrupted_batch_header_is_refused_not_truncated(tmp_path):
    partial = _journal(tmp_path)
    raw = bytearray(partial.read_bytes())
    second = raw.find(b"\xff\xff\xff\xff", raw.find(b"\xff\xff\xff\xff", 200) + 8)
    raw[second + 10 : second + 30] = b"\x13" * 20  # the second batch's header
    partial.write_bytes(bytes(raw))
    with pytest.raises(CaptureError, match="corrupt at byte .* refusing to truncate"):
        read_capture(partial)
    with pytest.raises(CaptureError, match="corrupt"):
        finalize_partial(partial)
    assert partial.exists()  # nothing removed


def test_journals_that_disagree_are_refused(tmp_path):
    path = tmp_path / "run.parquet"
    frames = b"".join(_frames(500))
    scene = hapfid.load_scene(SCENE_FILE).variant("fig07_spring_damper_delay-td05ms")
    from hapfid.capture.link import capture_record

    record = capture_record(scene, port="x", low_latency=False, baudrate=1, run="r",
                            emulator=True)
    w = CaptureWriter(path, record, wire=True)
    w.write_wire(encode_info(1000, "t") + frames)
    cols, _ = _parse(_frames(500))
    cols["position_m"] = cols["position_m"] + 1.0  # not what the wire says
    w.append(cols)
    w.close(finalize=False)
    with pytest.raises(CaptureError, match="journals disagree"):
        read_capture(w.partial)


def test_captures_are_readable_by_others(tmp_path):
    partial = _journal(tmp_path, batches=1)
    final = finalize_partial(partial)
    assert stat.S_IMODE(final.stat().st_mode) & 0o044 == 0o044


# --- scene binding ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def fig07():
    return hapfid.load_scene(SCENE_FILE)


def _sim_file(tmp_path, scene, name="sim0.parquet"):
    from hapfid.capture.logs import write_capture

    return write_capture(hapfid.simulate(scene, 2.0, seed=1), tmp_path / name)


def test_a_capture_of_another_scene_is_not_pooled(tmp_path, fig07):
    from hapfid.condition import estimate_condition

    other = _sim_file(tmp_path, fig07.variant("fig07_spring_damper_delay-td10ms"))
    target = fig07.variant("fig07_spring_damper_delay-td00ms")
    with pytest.raises(CaptureError, match="td10ms.*cannot be pooled into.*td00ms"):
        estimate_condition([other], target)


def test_a_capture_of_an_older_scene_version_is_refused(tmp_path, fig07):
    scene = fig07.variant("fig07_spring_damper_delay-td00ms")
    path = _sim_file(tmp_path, scene)
    changed = scene.with_values({"environment.stiffness_N_per_m": 60.0})
    with pytest.raises(CaptureError, match="different version.*environment.stiffness_N_per_m"):
        read_capture(path, scene=changed)
    reworded = Scene.from_dict({**scene.to_dict(), "description": "new words"})
    assert len(read_capture(path, scene=reworded)) == 2000  # free text is not the scene


def test_edited_binding_metadata_is_refused(tmp_path, fig07):
    scene = fig07.variant("fig07_spring_damper_delay-td00ms")
    path = _sim_file(tmp_path, scene)
    table = pq.read_table(path)
    meta = json.loads(table.schema.metadata[PARQUET_KEY.encode()])
    meta["capture"]["scene_sha256"] = "0" * 64
    edited = tmp_path / "edited.parquet"
    pq.write_table(table.replace_schema_metadata({PARQUET_KEY: json.dumps(meta)}), edited)
    with pytest.raises(CaptureError, match="scene_sha256 .* does not match"):
        read_capture(edited, scene=scene)


# --- the emulator's sequence faults over a real pty ---------------------------------------------
def test_collisions_duplicates_and_a_reset_over_a_pty_keep_the_run_going(tmp_path):
    from hapfid.capture.emulator import DeviceEmulator, Faults
    from hapfid.capture.link import capture_record, open_port, record_run

    scene = hapfid.load_scene(SCENE_FILE).variant("fig07_spring_damper_delay-td05ms")
    faults = Faults(collisions=(400, 1001), duplicates=(700,), reset_at=1500)
    emulator = DeviceEmulator(scene, 2.0, seed=1, faults=faults)
    path = tmp_path / "dev0.parquet"
    with emulator.open_pty() as tty:
        port, low = open_port(tty)
        record = capture_record(scene, port=tty, low_latency=low, baudrate=921600, run="dev0",
                                emulator=True)
        emulator.start()
        try:
            result = record_run(port, path, record, 2000)
        finally:
            port.close()
    stats = result.stats
    assert result.complete and stats.seq_anomalies == 2 and stats.duplicates == 1
    assert stats.seq_resets == 1 and stats.dropped == 2
    cap = read_capture(result.path, allow_gaps=True, scene=scene)
    assert len(cap) == 1998  # every frame sent intact, and only those
    sim = emulator.capture.column("position_m").astype(np.float32)
    kept = np.setdiff1d(np.arange(2000), [400, 1001])
    np.testing.assert_array_equal(cap.column("position_m"), sim[kept])
    assert cap.column("flags")[list(kept).index(1500)] & FLAG_SEQ_RESET


def test_cli_injects_emulator_faults(tmp_path, capsys):
    from hapfid.cli import main

    args = ["capture", "--scene", str(SCENE_FILE), "--variant", "td05ms", "--duration", "1",
            "--out-dir", str(tmp_path), "--no-progress"]
    assert main([*args, "--simulate", "--fault-drop", "3"]) == 2
    assert "add --emulate" in capsys.readouterr().err
    code = main([*args, "--emulate", "--fault-collide", "100", "--fault-duplicate", "200",
                 "--fault-reset", "600", "--fault-crc", "300", "--fault-drop", "5,6"])
    err = capsys.readouterr().err
    assert code == 0, err
    assert "1 bad frames (CRC)" in err and "4 dropped frames" in err
    assert "1 out-of-sequence and 1 duplicate frames discarded, 1 device resets" in err
    assert len(read_capture(tmp_path / "emu0.parquet", allow_gaps=True)) == 996


# --- capture files and metadata at the door ------------------------------------------------------
def _rewrite(tmp_path, source, *, meta=None, raw_meta=None, table=None, name="bad.parquet"):
    t = pq.read_table(source)
    record = json.loads(t.schema.metadata[PARQUET_KEY.encode()])
    if meta:
        meta(record)
    if table:
        t = table(t)
    text = raw_meta if raw_meta is not None else json.dumps(record)
    out = tmp_path / name
    pq.write_table(t.replace_schema_metadata({PARQUET_KEY: text}), out)
    return out


@pytest.mark.parametrize("period", ["abc", None, [0.001], True, -1e-3])
def test_a_bad_sample_period_in_the_metadata_is_refused_clearly(tmp_path, fig07, period):
    good = _sim_file(tmp_path, fig07.variant("fig07_spring_damper_delay-td00ms"))
    bad = _rewrite(tmp_path, good, meta=lambda r: r["capture"].update(sample_period_s=period))
    with pytest.raises(CaptureError, match=r"bad.parquet: metadata capture.sample_period_s"):
        read_capture(bad)


def test_deeply_nested_metadata_is_refused_clearly(tmp_path, fig07):
    good = _sim_file(tmp_path, fig07.variant("fig07_spring_damper_delay-td00ms"))
    bad = _rewrite(tmp_path, good, raw_meta="[" * 100_000 + "]" * 100_000)
    with pytest.raises(CaptureError, match="nested too deeply|not a mapping"):
        read_capture(bad)


def test_null_flags_are_refused(tmp_path, fig07):
    good = _sim_file(tmp_path, fig07.variant("fig07_spring_damper_delay-td00ms"))

    def nulls(t):
        flags = pa.array([None] + t.column("flags").to_pylist()[1:], type=pa.uint16())
        return t.set_column(t.schema.get_field_index("flags"), "flags", flags)

    with pytest.raises(CaptureError, match="column 'flags' has 1 null"):
        read_capture(_rewrite(tmp_path, good, table=nulls))


@pytest.mark.parametrize("factor", [1.24, 0.8, 1.01])
def test_a_wrong_metadata_sample_period_is_refused(tmp_path, fig07, factor):
    good = _sim_file(tmp_path, fig07.variant("fig07_spring_damper_delay-td00ms"))
    bad = _rewrite(tmp_path, good,
                   meta=lambda r: r["capture"].update(sample_period_s=1e-3 * factor))
    with pytest.raises(CaptureError, match="apart on average|not at the claimed"):
        read_capture(bad)


def test_a_late_tick_is_kept_not_taken_for_an_anomaly():
    k = np.arange(50)
    ts = k * 1000
    ts[20:] += 1400  # the device fell 1.4 periods behind at tick 20 and stayed late
    frames = encode_samples(k, ts, np.zeros(50), np.zeros(50), np.zeros(50),
                            np.zeros(50, np.uint16))
    cols, stats = _parse(frames)
    np.testing.assert_array_equal(cols["seq"], k)
    assert stats.seq_anomalies == 0 and stats.seq_resets == 0
