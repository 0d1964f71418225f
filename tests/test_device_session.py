"""A device session (hapfid.capture.session): what `snakemake capture_device` runs, on a pty."""

from __future__ import annotations

import os
import threading
import tty

import numpy as np
import pytest

import hapfid
from hapfid import read_capture
from hapfid._series import BAD_FLAGS, as_series
from hapfid.capture.emulator import DeviceEmulator
from hapfid.capture.session import capture_device, device_plan

BENCH = """\
name: bench
device: {mass_kg: 0.1, damping_Ns_per_m: 0.1}
environment: {type: spring_damper, stiffness_N_per_m: 50.0, damping_Ns_per_m: 1.0}
render: {sample_period_s: 0.001}
effects: {sampling: {}}
excitation: {type: chirp, amplitude_N: 1.0, duration_s: 0.5, f_start_hz: 1.0, f_stop_hz: 20.0,
             seed: 1}
"""


@pytest.fixture
def bench(tmp_path):
    path = tmp_path / "bench.yaml"
    path.write_text(BENCH)
    return path


def test_a_session_records_the_missing_runs_on_frame_boundaries(bench, tmp_path):
    plan = device_plan([{"scene": str(bench)}], runs=2)
    caps = tmp_path / "caps"
    emulator = DeviceEmulator(hapfid.load_scene(bench), 2.0)
    lines = []
    with emulator.open_pty() as port:  # at the device rate: the pty never fills up
        emulator.start()  # already streaming when the session opens the port, each run
        report = capture_device(plan, port, capture_dir=caps, silent_timeout_s=2.0,
                                say=lines.append)
    assert report.no_device is None
    assert [p.name for p in report.written] == ["dev0.parquet", "dev1.parquet"]
    assert len(lines) == 2 and all(line.startswith("bench: wrote ") for line in lines)
    for path in report.written:
        cap = read_capture(path)
        seq = cap.column("seq").astype(np.int64)
        assert len(cap) == 500 and np.array_equal(seq, seq[0] + np.arange(500))
        # joined mid-stream, yet no sample is marked resynchronized: estimable as it is
        assert not np.any(cap.column("flags").astype(np.int64) & BAD_FLAGS)
        as_series(cap)  # what the estimators read: it refuses a flagged sample
        assert cap.source == "device" and cap.metadata["rule"] == "snakemake capture_device"
    assert sorted(p.name for p in (caps / "bench").iterdir()) == ["dev0.parquet", "dev1.parquet"]
    # a second session keeps both and does not even open the port
    again = capture_device(plan, str(tmp_path / "no-such-port"), capture_dir=caps,
                           say=lines.append)
    assert again.written == [] and [p.name for p in again.kept] == ["dev0.parquet",
                                                                     "dev1.parquet"]
    assert again.no_device is None


def test_no_device_answering_leaves_nothing(bench, tmp_path):
    plan = device_plan([{"scene": str(bench)}])
    caps = tmp_path / "caps"
    report = capture_device(plan, str(tmp_path / "no-such-port"), capture_dir=caps)
    assert report.no_device.startswith("no device: ") and "cannot open the port" in \
        report.no_device
    master, slave = os.openpty()
    tty.setraw(slave)
    try:
        port = os.ttyname(slave)
        report = capture_device(plan, port, capture_dir=caps, silent_timeout_s=0.3)
        assert report.no_device == f"no device answering on {port}: nothing received in 0.3 s"
        # bytes, but never a frame (a wrong baud rate), sent once the port is open (opening it
        # flushes what was buffered)
        garbage = threading.Timer(0.1, os.write, (master, bytes(range(256)) * 4))
        garbage.start()
        report = capture_device(plan, port, capture_dir=caps, silent_timeout_s=0.3,
                                baudrate=9600)
        garbage.join()
        assert report.no_device == (f"no device answering on {port}: 1024 bytes but no valid "
                                    "frame in 0.3 s (check the baud rate, 9600)")
    finally:
        os.close(master)
        os.close(slave)
    assert report.written == [] and not (caps / "bench").exists()  # not even a journal


def test_a_scene_the_device_cannot_generate_is_refused(tmp_path):
    path = tmp_path / "noise.yaml"
    path.write_text(BENCH.replace("name: bench", "name: noise").replace(
        "type: chirp, amplitude_N: 1.0, duration_s: 0.5, f_start_hz: 1.0, f_stop_hz: 20.0,",
        "type: white_noise, amplitude_N: 1.0, duration_s: 0.5,"))
    with pytest.raises(hapfid.SceneError, match="excitation.type"):
        capture_device(device_plan([{"scene": str(path)}]), "loop://", capture_dir=tmp_path)
