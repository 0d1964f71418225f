"""The serial link end to end over a real pty at 1 kHz, with injected faults; the CLI."""

from __future__ import annotations

import threading

import numpy as np
import pytest
from conftest import ROOT

import hapfid
from hapfid.capture import capture_files, capture_plan, run_seed
from hapfid.capture.emulator import EMULATOR_FIRMWARE, DeviceEmulator, Faults
from hapfid.capture.link import (
    DeviceGoneError,
    DeviceSilentError,
    LinkError,
    capture_record,
    find_port,
    open_port,
    record_run,
)
from hapfid.capture.logs import PARTIAL_SUFFIX, read_capture
from hapfid.cli import main

SCENE_FILE = ROOT / "config" / "scenes" / "fig07_spring_damper_delay.yaml"
DURATION_S = 2.0
N = 2000


@pytest.fixture(scope="module")
def scene():
    return hapfid.load_scene(SCENE_FILE).variant("fig07_spring_damper_delay-td05ms")


def _run_over_pty(scene, tmp_path, faults, silent_timeout_s=1.0):
    emulator = DeviceEmulator(scene, DURATION_S, seed=1, faults=faults)
    path = tmp_path / "dev0.parquet"
    with emulator.open_pty() as tty:
        port, low_latency = open_port(tty)
        record = capture_record(scene, port=tty, low_latency=low_latency, baudrate=921600,
                                run="dev0", emulator=True)
        emulator.start()
        try:
            result = record_run(port, path, record, N, silent_timeout_s=silent_timeout_s)
        finally:
            port.close()
    return emulator, result


def _sent(emulator):
    return np.array(emulator.report.sent_seq)


def test_clean_stream_keeps_every_frame(scene, tmp_path):
    emulator, result = _run_over_pty(scene, tmp_path, Faults())
    cap = read_capture(result.path)
    assert len(cap) == N and result.stats.bytes_skipped == 0 and result.stats.crc_errors == 0
    np.testing.assert_array_equal(cap.column("seq"), np.arange(N))
    sim = emulator.capture
    for col in ("position_m", "force_command_N", "force_exogenous_N"):
        np.testing.assert_array_equal(cap.column(col), sim.column(col).astype(np.float32))
    assert cap.source == "emulator" and cap.info["device"]["firmware"] == EMULATOR_FIRMWARE
    assert cap.info["complete"] is True and cap.sample_period_s == 1e-3


def test_one_percent_garbage_keeps_every_valid_frame_and_counts_it(scene, tmp_path):
    emulator, result = _run_over_pty(scene, tmp_path, Faults(garbage_fraction=0.01, seed=5))
    rep, stats = emulator.report, result.stats
    assert rep.garbage_bytes > 0.005 * N * 26
    assert len(read_capture(result.path)) == N
    assert stats.bytes_skipped == rep.garbage_bytes
    assert stats.resyncs == rep.garbage_bursts
    assert stats.crc_errors == 0 and stats.dropped == 0


def test_drops_and_crc_errors_detected_exactly(scene, tmp_path):
    faults = Faults(drops=(10, 11, 12, 999, 1500), crc_errors=(50, 1700))
    emulator, result = _run_over_pty(scene, tmp_path, faults)
    cap = read_capture(result.path, allow_gaps=True)
    lost = set(faults.drops) | set(faults.crc_errors)
    assert result.stats.dropped == len(lost) and result.stats.crc_errors == 2
    assert set(range(N)) - set(cap.column("seq").tolist()) == lost
    np.testing.assert_array_equal(cap.column("seq"), _sent(emulator))
    with pytest.raises(hapfid.CaptureError, match="lost frame"):
        read_capture(result.path)


def test_disconnect_leaves_readable_partial_with_every_flushed_frame(scene, tmp_path):
    with pytest.raises(DeviceGoneError, match="frames kept in .*partial") as err:
        _run_over_pty(scene, tmp_path, Faults(disconnect_at=1200))
    kept = err.value.recording
    partial = tmp_path / f"dev0.parquet{PARTIAL_SUFFIX}"
    assert kept.path == partial and not (tmp_path / "dev0.parquet").exists()
    cap = read_capture(partial)
    # Every frame the host received is in the file; only bytes still in flight in the
    # pty when the line dropped (at most a write or two) can be missing.
    assert len(cap) == kept.frames_kept >= 1200 - 5
    np.testing.assert_array_equal(cap.column("seq"), np.arange(kept.frames_kept))


def test_stall_shorter_than_timeout_loses_nothing_longer_is_silent(scene, tmp_path):
    _, result = _run_over_pty(scene, tmp_path, Faults(stall_at=500, stall_s=0.3))
    assert len(read_capture(result.path)) == N
    with pytest.raises(DeviceSilentError, match="silent for 0.2 s"):
        _run_over_pty(scene, tmp_path / "b", Faults(stall_at=500, stall_s=0.6),
                      silent_timeout_s=0.2)
    assert len(read_capture(tmp_path / "b" / f"dev0.parquet{PARTIAL_SUFFIX}")) == 500


def test_loop_url_carries_the_protocol(scene, tmp_path):
    """pyserial's loop:// holds 4096 bytes; its writer blocks when full, so nothing is lost."""
    emulator = DeviceEmulator(scene, 0.5, seed=2, faults=Faults(garbage_fraction=0.01, seed=1))
    port, _ = open_port("loop://")
    record = capture_record(scene, port="loop://", low_latency=False, baudrate=921600,
                            run="loop", emulator=True)
    writer = threading.Thread(target=emulator.stream, args=(port.write,), daemon=True)
    writer.start()
    result = record_run(port, tmp_path / "loop.parquet", record, 500)
    writer.join()
    assert len(read_capture(result.path)) == 500
    assert result.stats.bytes_skipped == emulator.report.garbage_bytes


def test_discovery_names_what_is_attached():
    with pytest.raises(LinkError, match="VID:PID 1234:abcd"):
        find_port(0x1234, 0xABCD)
    with pytest.raises(LinkError, match="cannot open"):
        open_port("/dev/does-not-exist")


def test_cli_simulate_and_refusals(tmp_path, capsys):
    args = ["capture", "--scene", str(SCENE_FILE), "--variant", "td10ms", "--simulate",
            "--duration", "1", "--out-dir", str(tmp_path)]
    assert main(args) == 0
    assert main(args) == 0  # a second run gets the next free name, never overwrites
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clisim0.parquet", "clisim1.parquet"]
    cap = read_capture(tmp_path / "clisim0.parquet")
    assert cap.source == "simulator" and cap.scene.delay_s == 0.010
    # every run draws its own excitation, none repeats a workflow run (runs 0, 1, ...)
    seeds = {read_capture(tmp_path / f"clisim{i}.parquet").info["seed"] for i in (0, 1)}
    workflow = {run_seed(cap.scene, r) for r in range(100)}
    assert len(seeds) == 2 and not seeds & workflow
    assert "source: simulator" in capsys.readouterr().err
    assert main(["capture", "--scene", str(SCENE_FILE), "--simulate"]) == 2
    assert "give --variant" in capsys.readouterr().err


def test_captures_for_adds_dropped_in_files(tmp_path):
    plan = capture_plan([{"scene": str(SCENE_FILE), "runs": 2}])
    name = "fig07_spring_damper_delay-td00ms"
    assert sorted(plan) == [f"fig07_spring_damper_delay-td{d}ms" for d in ("00", "05", "10")]
    assert capture_files(name, plan, tmp_path) == [
        str(tmp_path / name / "sim0.parquet"), str(tmp_path / name / "sim1.parquet")]
    (tmp_path / name).mkdir()
    (tmp_path / name / "dev0.parquet").write_bytes(b"")
    assert str(tmp_path / name / "dev0.parquet") in capture_files(name, plan, tmp_path)
    with pytest.raises(ValueError, match="list its scene file under capture.scenes"):
        capture_files("nope", plan, tmp_path)
