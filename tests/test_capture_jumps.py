"""Issue 29: valid-CRC sequence jumps never end a run or lose a frame; the period is bound.

A seeded slice of ``benchmarks/frame_jumps.py`` (the full campaign is the benchmark), every
jump offset of one stream, the issue's cases over a real pty driven by the device emulator,
faults on a run's last frames, and the sample period bound to the scene at every door.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pyarrow.parquet as pq
import pytest
from conftest import ROOT

import hapfid
from benchmarks.frame_jumps import CATEGORIES, every_offset, run_category
from hapfid.capture.emulator import TAIL_FRAMES, DeviceEmulator, Faults
from hapfid.capture.link import DevicePeriodError, capture_record, open_port, record_run
from hapfid.capture.logs import (
    PARTIAL_SUFFIX,
    Capture,
    CaptureWriter,
    finalize_partial,
    read_capture,
    wire_journal_path,
    write_capture,
)
from hapfid.capture.protocol import LinkStats, encode_info, encode_samples
from hapfid.cli import main
from hapfid.exceptions import CaptureError
from hapfid.provenance import PARQUET_KEY

SCENE_FILE = ROOT / "config" / "scenes" / "fig07_spring_damper_delay.yaml"
#: Streams per category in the suite (5 categories: 300 in all; the benchmark runs 10^4).
STREAMS = 60


@pytest.mark.parametrize("category", CATEGORIES)
def test_seeded_jump_streams_keep_exactly_the_intact_frames(category):
    result = run_category(category, STREAMS, n=200)
    assert result["clear"] == result["cases"] == STREAMS, result


@pytest.mark.parametrize(("jump", "clock", "knows_period"), [
    (900, False, False), (900, False, True), (2, False, True), (3, False, False),
    (-1, False, True), (5, True, False), (500, True, True), (-40, True, True),
])
def test_a_jump_at_every_offset_of_one_stream_is_discarded_alone(jump, clock, knows_period):
    # 60 frames, the first info frame before frame 20: a third of the offsets precede it
    result = every_offset(60, 20, jump, clock, knows_period)
    assert result["clear"] == 60 and result["data_lost"] == 0, result


@pytest.mark.parametrize("kind", ["insert", "drops", "reset"])
def test_other_faults_at_every_offset(kind):
    # (a restart needs frames before it to restart from: the first offsets are plain frames)
    result = every_offset(40, 10, 700, False, True, kind=kind)
    assert result["clear"] == 40, result


# --- over a real pty, from the device emulator ---
@pytest.fixture(scope="module")
def scene():
    return hapfid.load_scene(SCENE_FILE).variant("fig07_spring_damper_delay-td05ms")


def _record(scene, tmp_path, faults, n=1000, record_scene=None, emulate=None):
    emulator = DeviceEmulator(emulate or scene, n * scene.sample_period_s, seed=4,
                              faults=faults)
    path = tmp_path / "dev0.parquet"
    with emulator.open_pty(realtime=False) as tty:
        port, low = open_port(tty)
        record = capture_record(record_scene or scene, port=tty, low_latency=low,
                                baudrate=921600, run="dev0", emulator=True)
        emulator.start()
        try:
            result = record_run(port, path, record, n, silent_timeout_s=0.5)
        finally:
            port.close()
    return emulator, result


def _holds_every_sent_frame(emulator, result, n=1000):
    """The capture is the n sample periods from the first intact frame, every one kept."""
    cap = read_capture(result.path, allow_gaps=True)
    rep = emulator.report
    sent = np.r_[rep.sent_seq, np.arange(rep.frames_total, rep.frames_total + rep.tail_sent)]
    sent = sent[sent < sent[0] + n]
    np.testing.assert_array_equal(cap.column("seq"), sent)  # host seq = the run's frame index
    sim = emulator.capture.column("position_m").astype(np.float32)
    run = sent < rep.frames_total
    np.testing.assert_array_equal(cap.column("position_m")[run], sim[sent[run]])
    assert result.complete and cap.info["complete"] is True
    assert not result.path.with_name(result.path.name + PARTIAL_SUFFIX).exists()
    return cap


@pytest.mark.parametrize(("jump", "clock", "first_info_at"), [
    (900, False, 300), (2, False, 0), (3, False, 0), (5, True, 0), (500, True, 0)])
def test_the_issues_jump_neither_ends_the_run_nor_loses_a_frame(scene, tmp_path, jump, clock,
                                                                 first_info_at):
    faults = Faults(collisions=(100,), collision_jump=jump, collision_clock=clock,
                    first_info_at=first_info_at)
    emulator, result = _record(scene, tmp_path, faults)
    cap = _holds_every_sent_frame(emulator, result)
    s = result.stats
    assert len(cap) == 999 and s.seq_anomalies == 1 and s.seq_resets == 0
    assert s.dropped == 1 and s.gaps == 1  # the collided frame, and only it
    assert "1 dropped frames in 1 gaps" in result.summary()
    assert "0 device resets" in result.summary()
    assert not wire_journal_path(result.path.with_name("dev0.parquet.partial")).exists()


@pytest.mark.parametrize("faults", [
    Faults(drops=(999,)), Faults(drops=(997, 998, 999)), Faults(crc_errors=(999,)),
    Faults(collisions=(999,)), Faults(collisions=(998,), collision_jump=1,
                                      collision_clock=True),
    Faults(duplicates=(999,)), Faults(reset_at=998), Faults(collisions=(0,)),
    Faults(collisions=(0,), collision_jump=3, collision_clock=True),
], ids=["drop-last", "drop-last-3", "crc-last", "collide-last", "collide-clock-998",
        "duplicate-last", "reset-998", "collide-0", "collide-clock-0"])
def test_faults_at_the_ends_of_a_run_leave_a_complete_capture(scene, tmp_path, faults):
    emulator, result = _record(scene, tmp_path, faults)
    _holds_every_sent_frame(emulator, result)
    assert result.stats.seq_resets == (faults.reset_at is not None)  # frame 0 is no reset
    assert result.stats.frames_after_run <= TAIL_FRAMES


def test_a_device_at_another_period_is_refused_naming_both(scene, tmp_path):
    base = hapfid.load_scene(SCENE_FILE).variant("fig07_spring_damper_delay-td00ms")
    slow = base.with_values({"render.sample_period_s": 0.002})
    refusal = r"0\.002 s is not the sample period of scene .*0\.001 s"
    with pytest.raises(DevicePeriodError, match=refusal) as err:
        _record(base, tmp_path, Faults(), n=200, emulate=slow)
    assert "frames kept in" in str(err.value) and "\n" not in str(err.value)
    partial = tmp_path / f"dev0.parquet{PARTIAL_SUFFIX}"
    assert partial.exists() and wire_journal_path(partial).exists()  # nothing thrown away


# --- the sample period bound to the scene ---
@pytest.fixture(scope="module")
def td00():
    return hapfid.load_scene(SCENE_FILE).variant("fig07_spring_damper_delay-td00ms")


def test_import_at_another_period_is_refused_naming_both(td00, tmp_path, capsys):
    slow = td00.with_values({"render.sample_period_s": 0.002})
    d = hapfid.simulate(slow, 1.0, seed=1).data
    log = tmp_path / "log.csv"
    d.rename(columns={"time_s": "t", "position_m": "x", "force_exogenous_N": "f",
                      "force_command_N": "u"})[["t", "x", "f", "u"]].to_csv(log, index=False)
    args = ["import", str(log), "--scene", str(SCENE_FILE), "--variant", "td00ms", "--map",
            "time=t,position=x,force=f,command=u", "--out-dir", str(tmp_path / "caps")]
    assert main([*args, "--sample-period", "0.002"]) == 2
    err = capsys.readouterr().err
    assert "--sample-period = 0.002 s is not the sample period of scene" in err
    assert "0.001 s" in err
    assert str(log) in err and len(err.strip().splitlines()) == 1
    assert main([*args, "--sample-period", "0.0010005"]) == 2  # within 0.1 %: the log's own
    assert "median time step" in capsys.readouterr().err   # ... step is then refused
    assert not (tmp_path / "caps").exists() or not any((tmp_path / "caps").iterdir())


def _foreign_period_capture(td00, tmp_path):
    """What the old import made of a 2 ms log: td00ms's scene, a 2 ms period."""
    slow = td00.with_values({"render.sample_period_s": 0.002})
    cap = hapfid.simulate(slow, 2.0, seed=2)
    info = dict(cap.info, scene=td00.to_dict(), scene_name=td00.name,
                scene_sha256=td00.sha256(), sample_period_s=0.002)
    return write_capture(Capture(cap.data, dict(cap.metadata, capture=info)),
                         tmp_path / "dev9.parquet")


def test_read_and_pooling_refuse_a_capture_at_another_period(td00, tmp_path):
    from hapfid.condition import estimate_condition

    odd = _foreign_period_capture(td00, tmp_path)
    assert len(read_capture(odd)) == 1000  # a valid capture of a 2 ms run ...
    refusal = r"= 0\.002 s is not the sample period of scene .*0\.001 s"
    with pytest.raises(CaptureError, match="dev9.parquet: metadata capture.sample_period_s "
                       + refusal):
        read_capture(odd, scene=td00)  # ... but not of this condition
    good = write_capture(hapfid.simulate(td00, 2.0, seed=1), tmp_path / "sim0.parquet")
    with pytest.raises(CaptureError, match="dev9.parquet.*" + refusal):
        estimate_condition([good, odd], td00, window_points=100)
    meta = json.loads(pq.read_schema(good).metadata[PARQUET_KEY.encode()])
    assert meta["capture"]["sample_period_s"] == td00.sample_period_s  # the normal case binds


# --- the wire journal stays unless every byte is accounted for ---
def test_the_wire_journal_stays_when_bytes_are_unaccounted(scene, tmp_path, monkeypatch):
    k = np.arange(50)
    frames = encode_samples(k, k * 1000, np.zeros(50), np.zeros(50), np.zeros(50),
                            np.zeros(50, np.uint16))
    record = capture_record(scene, port="x", low_latency=False, baudrate=1, run="r",
                            emulator=True)

    def finalize(name):  # a killed recorder's journals: only the wire journal has the rows
        w = CaptureWriter(tmp_path / name, record, wire=True)
        w.write_wire(encode_info(1000, "t") + b"".join(frames))
        w.close(finalize=False)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            final = finalize_partial(w.partial)
        kept = [str(c.message) for c in caught if "wire journal are in no row" in str(c.message)]
        return final, wire_journal_path(w.partial), kept

    final, wire, kept = finalize("a.parquet")  # every byte accounted for: the journal goes
    assert len(read_capture(final)) == 50 and not wire.exists() and not kept
    monkeypatch.setattr(LinkStats, "unaccounted_bytes", lambda self: 26)  # a parser's slip
    final, wire, kept = finalize("b.parquet")
    assert wire.exists() and len(kept) == 1 and str(wire) in kept[0]
    assert read_capture(final).info["journal"]["wire_kept"] == wire.name
