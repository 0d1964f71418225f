"""The reference firmware (firmware/), built for the host: framing, the loop's law, a capture.

Built once per module into a temp dir with the system C compiler (ISO C99, -Werror); the
tests skip, with that reason, only where no C compiler exists.
"""

from __future__ import annotations

import os
import struct
import subprocess
import tty

import numpy as np
import pytest
import yaml
from conftest import ROOT, make_scene
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.signal import lfilter as signal_lfilter

import hapfid
from hapfid import read_capture
from hapfid.capture import firmware as fw
from hapfid.capture.protocol import (
    SAMPLE_DTYPE,
    FrameParser,
    crc16,
    encode_info,
    encode_samples,
)
from hapfid.simulation import excitation_force

SCENE_FILE = ROOT / "config" / "scenes" / "fig07_spring_damper_delay.yaml"
#: The paper's Fig. 7 display as the firmware renders it (its own copy, so that changes to the
#: shared scene files, e.g. a sensor-noise effect that only a real device brings, leave these
#: tests alone): K = 50 N/m, B = 1 N s/m, w0 = 125 rad/s, three delays, T = 1 ms.
FW_SCENE = {
    "name": "fw_fig07",
    "device": {"mass_kg": 0.094, "damping_Ns_per_m": 0.10},
    "environment": {"type": "spring_damper", "stiffness_N_per_m": 50.0, "damping_Ns_per_m": 1.0},
    "render": {"sample_period_s": 0.001},
    "effects": {"sampling": {}, "velocity_filter": {"cutoff_rad_s": 125.0},
                "delay": {"delay_s": 0.0}},
    "excitation": {"type": "white_noise", "amplitude_N": 1.0, "duration_s": 120.0, "seed": 7},
    "variants": [{"label": f"t_d = {ms} ms", "id": f"td{ms:02d}ms",
                  "set": {"effects.delay.delay_s": ms / 1000}} for ms in (0, 5, 10)],
}
LAW_RTOL = 1e-9  # the captured loop equals hapfid.simulate to this, relative to the signal
F32 = 2.0**-24  # float32 rounding, relative (half an ulp)

pytestmark = pytest.mark.skipif(
    fw.find_compiler() is None,
    reason="no C compiler (cc, gcc or clang) on PATH: the firmware's host build needs one",
)


@pytest.fixture(scope="module")
def build(tmp_path_factory):
    return fw.build_host(tmp_path_factory.mktemp("firmware-build"))


def _run_host(build, scene, force, tmp_path, *extra, out=None):
    force_file = fw.write_force(force, tmp_path / "force.f64")
    trace = tmp_path / "trace.csv"
    frames = tmp_path / "frames.bin" if out is None else out
    cmd = [str(build.host), *fw.host_arguments(scene), "--force", str(force_file),
           "--trace", str(trace), "--out", str(frames), *extra]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    return fw.read_trace(trace), frames


def _frames_tool(build, data: bytes) -> bytes:
    done = subprocess.run([str(build.frames)], input=data, capture_output=True, check=False)
    assert done.returncode == 0, done.stderr
    return done.stdout


# --- framing: the C encoder and CRC against the Python protocol ----------------------------
def test_crc_check_value(build):
    assert _frames_tool(build, b"C\x09\x00123456789") == (0x29B1).to_bytes(2, "little")


_f32 = st.floats(width=32, allow_nan=False)
_values = st.tuples(_f32, _f32, _f32, st.integers(0, 2**16 - 1))
_samples = st.lists(
    st.tuples(st.integers(0, 2**16 - 1), st.integers(0, 2**32 - 1), _f32, _f32, _f32,
              st.integers(0, 2**16 - 1)),
    min_size=1, max_size=40,
)


def _encode_records(info, samples, blobs=()):
    records = [b"I" + struct.pack("<IB", info[0], len(info[1])) + info[1].encode()]
    records += [b"S" + struct.pack("<HIfffH", *smp) for smp in samples]
    records += [b"C" + struct.pack("<H", len(b)) + b for b in blobs]
    return b"".join(records)


@settings(max_examples=60, deadline=None)
@given(
    samples=_samples,
    period_us=st.integers(0, 2**32 - 1),
    text=st.text(st.characters(min_codepoint=32, max_codepoint=126), max_size=80),
    blobs=st.lists(st.binary(max_size=300), max_size=8),
)
def test_c_frames_and_crc_equal_the_python_encoder(build, samples, period_us, text, blobs):
    """Any field values (seq, timestamps, floats, flags): byte for byte the Python frames."""
    out = _frames_tool(build, _encode_records((period_us, text), samples, blobs))
    info = encode_info(period_us, text)  # the text truncated to 60 bytes, like the C
    cols = list(zip(*samples, strict=True))
    frames_end = len(info) + 26 * len(samples)
    assert out[:frames_end] == info + b"".join(encode_samples(*(np.array(c) for c in cols)))
    crcs = out[frames_end:]
    assert [int.from_bytes(crcs[2 * i: 2 * i + 2], "little") for i in range(len(blobs))] == [
        crc16(b) for b in blobs
    ]
    wire = np.frombuffer(out[len(info): frames_end], dtype=SAMPLE_DTYPE)
    for i, name in enumerate(("seq", "timestamp_us", "position_m", "force_command_N",
                              "force_exogenous_N", "flags")):
        np.testing.assert_array_equal(wire[name], np.array(cols[i], dtype=wire[name].dtype))


@settings(max_examples=40, deadline=None)
@given(
    values=st.lists(_values, min_size=2, max_size=40),
    seq0=st.integers(0, 2**16 - 1),
    ts0=st.integers(0, 2**32 - 1),
    period_us=st.integers(1, 100_000),
    text=st.text(st.characters(min_codepoint=32, max_codepoint=126), max_size=60),
    flip=st.integers(0, 10**9),
)
def test_python_parser_reads_a_c_stream_and_one_flipped_bit_loses_one_frame(
        build, values, seq0, ts0, period_us, text, flip):
    """A device's stream (consecutive seq and timestamps, wrapping): the host parser reads it."""
    n = len(values)
    samples = [((seq0 + i) % 2**16, (ts0 + i * period_us) % 2**32, *v)
               for i, v in enumerate(values)]
    out = _frames_tool(build, _encode_records((period_us, text), samples))
    parser = FrameParser()
    parsed = parser.feed(out)
    assert parser.stats.frames == n and parser.stats.bytes_skipped == 0
    assert parser.stats.firmware == text and parser.stats.sample_period_us == period_us
    np.testing.assert_array_equal(parsed["seq"].astype(np.int64) - int(parsed["seq"][0]),
                                  np.arange(n))
    np.testing.assert_allclose(parsed["time_s"], np.arange(n) * period_us * 1e-6, rtol=1e-12)
    for i, name in enumerate(("position_m", "force_command_N", "force_exogenous_N")):
        np.testing.assert_array_equal(parsed[name], np.array([v[i] for v in values],
                                                             dtype=np.float32))
    # one flipped bit in one C frame (after the sync word) loses that frame alone
    info_len = len(encode_info(period_us, text))
    k = 1 + flip % (n - 1)  # not the first: the run's start is a frame the host has seen
    bit = (flip // n) % (8 * 24)
    data = bytearray(out)
    data[info_len + 26 * k + 2 + bit // 8] ^= 1 << (bit % 8)
    parser = FrameParser()
    parser.feed(bytes(data))
    parser.finish()
    assert parser.stats.frames == n - 1
    assert parser.stats.crc_errors + parser.stats.resyncs >= 1


# --- the loop's law: the C loop equals hapfid.simulate ---------------------------------------
def _scenes():
    base = hapfid.Scene.from_dict(FW_SCENE)
    yield from (s for _, s in base.variants())
    yield make_scene(env="spring", K=100.0, cutoff_rad_s=None, delay_s=None, name="spring")
    yield make_scene(env="damper", B=2.0, cutoff_rad_s=30.0, delay_s=0.003, name="damper")
    sat = make_scene(m=0.094, K=50.0, B=1.0, delay_s=0.002, name="saturated").to_dict()
    sat["effects"]["saturation"] = {"max_force_N": 0.05}
    sat["effects"]["quantization"] = {"resolution_m": 2e-5}
    yield hapfid.Scene.from_dict(sat)


@pytest.mark.parametrize("scene", list(_scenes()), ids=lambda s: s.name)
def test_c_loop_equals_simulate_to_1e9(build, scene, tmp_path):
    force = fw.scene_force(scene, duration_s=2.0, seed=11)
    trace, frames = _run_host(build, scene, force, tmp_path)
    np.testing.assert_array_equal(trace["force_exogenous_N"], force)
    # The C loop evaluates the stepwise path's arithmetic in the same order (here it is
    # bit-identical). The linear path (lfilter of the closed loop) differs from both by its
    # own rounding: ~1e-11 of the signal with a spring, but up to ~7e-10 for a pure damper,
    # whose position integrates (a pole at z = 1), so a damper is held to the stepwise path.
    paths = ("auto", "stepwise") if scene.K > 0 else ("stepwise",)
    for path in paths:
        sim = hapfid.simulate(scene, force=force, path=path)
        for col in ("position_m", "force_command_N"):
            want = sim.column(col)
            np.testing.assert_allclose(trace[col], want, rtol=0,
                                       atol=LAW_RTOL * np.max(np.abs(want)))
        np.testing.assert_array_equal(trace["flags"], sim.column("flags"))
    if scene.has("saturation"):
        assert trace["flags"].any()  # the limit is reached and flagged
    # the frames carry the trace rounded to float32, nothing else
    parser = FrameParser()
    cols = parser.feed(frames.read_bytes())
    assert parser.stats.frames == force.size and parser.stats.crc_errors == 0
    assert parser.stats.sample_period_us == round(scene.sample_period_s * 1e6)
    for col in ("position_m", "force_command_N", "force_exogenous_N"):
        np.testing.assert_array_equal(cols[col], trace[col].astype(np.float32))


def test_scene_force_is_the_simulators_excitation():
    scene = hapfid.load_scene(SCENE_FILE).variant("fig07_spring_damper_delay-td05ms")  # any
    sim = hapfid.simulate(scene, duration_s=3.0, seed=4)
    np.testing.assert_array_equal(fw.scene_force(scene, 3.0, seed=4),
                                  sim.column("force_exogenous_N"))


@settings(max_examples=15, deadline=None)
@given(m=st.floats(0.01, 2.0), b=st.floats(0.0, 5.0), T=st.sampled_from([1e-4, 5e-4, 1e-3]))
def test_c_closed_form_plant_equals_the_matrix_exponential(build, m, b, T, tmp_path_factory):
    """hf_plant_from_device (expm1 and a series) against Plant (scipy's expm, augmented)."""
    tmp = tmp_path_factory.mktemp("plant")
    scene = make_scene(m=m, b=b, T=T, K=30.0, B=0.5, cutoff_rad_s=None, delay_s=None)
    force = np.sin(np.arange(2000) * 0.05) + 0.3
    trace, _ = _run_host(build, scene, force, tmp)  # --plant from expm (Plant)
    closed = fw.host_arguments(scene)
    closed = closed[: closed.index("--plant")]  # the same loop, the device from (m, b) in C
    done = subprocess.run(
        [str(build.host), *closed, "--mass-kg", repr(m), "--device-damping", repr(b),
         "--force", str(tmp / "force.f64"), "--trace", str(tmp / "closed.csv"),
         "--out", os.devnull], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    other = fw.read_trace(tmp / "closed.csv")
    ref = np.max(np.abs(trace["position_m"]))
    np.testing.assert_allclose(other["position_m"], trace["position_m"], rtol=0, atol=1e-12 * ref)


@pytest.mark.parametrize(
    "excitation",
    [{"type": "sine", "amplitude_N": 0.7, "frequency_hz": 3.3},
     {"type": "chirp", "amplitude_N": 1.2, "f_start_hz": 0.1, "f_stop_hz": 25.0}],
    ids=["sine", "chirp"],
)
def test_on_device_excitation_equals_the_scenes(build, excitation, tmp_path):
    T, n = 1e-3, 20000
    e = excitation
    spec = (f"sine:{e['amplitude_N']!r}:{e['frequency_hz']!r}" if e["type"] == "sine" else
            f"chirp:{e['amplitude_N']!r}:{e['f_start_hz']!r}:{e['f_stop_hz']!r}:{n * T!r}")
    scene = make_scene(T=T)
    done = subprocess.run(
        [str(build.host), *fw.host_arguments(scene), "--excite", spec, "--samples", str(n),
         "--trace", str(tmp_path / "t.csv"), "--out", os.devnull],
        capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    got = fw.read_trace(tmp_path / "t.csv")["force_exogenous_N"]
    want = excitation_force(e, n, T, np.random.default_rng(0))
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * e["amplitude_N"])


def test_host_refuses_what_the_firmware_does_not_render():
    noisy = make_scene().to_dict()
    noisy["effects"]["noise"] = {"std_m": 1e-5}
    with pytest.raises(hapfid.SceneError, match="effects.noise.*does not simulate"):
        fw.host_arguments(hapfid.Scene.from_dict(noisy))
    with pytest.raises(hapfid.SceneError, match="sampling"):
        fw.host_arguments(make_scene(sampling=False, delay_s=None))


def test_host_usage_errors_name_the_option(build):
    done = subprocess.run([str(build.host), "--period-s", "0.001", "--bogus", "1"],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 2 and "unknown option: --bogus" in done.stderr
    done = subprocess.run([str(build.host), "--period-s", "0.001", "--mass-kg", "0.1",
                           "--samples", "5"], capture_output=True, text=True, check=False)
    assert done.returncode == 2 and "--force and --excite" in done.stderr


# --- a capture: hapfid capture --port records the firmware like a device -------------------
def test_hapfid_capture_records_the_host_firmware_over_a_pty(build, tmp_path):
    from hapfid.cli import main

    scene_file = tmp_path / "fw_fig07.yaml"
    scene_file.write_text(yaml.safe_dump(FW_SCENE, sort_keys=False))
    scene = hapfid.load_scene(scene_file).variant("fw_fig07-td05ms")
    duration_s, slack_s = 2.0, 4.0
    force = fw.scene_force(scene, duration_s + slack_s, seed=21)
    trace, _ = _run_host(build, scene, force, tmp_path)  # the double-precision law
    master, slave = os.openpty()
    tty.setraw(slave)
    port = os.ttyname(slave)
    force_file = fw.write_force(force, tmp_path / "pty-force.f64")
    # The firmware streams from power-up at its own rate; the host joins when it opens the port.
    proc = subprocess.Popen(
        [str(build.host), *fw.host_arguments(scene), "--force", str(force_file), "--realtime"],
        stdout=master, stderr=subprocess.PIPE)
    os.close(master)
    try:
        status = main(["capture", "--scene", str(scene_file), "--variant", "td05ms",
                       "--port", port, "--duration", str(duration_s), "--run", "fw0",
                       "--out-dir", str(tmp_path / "captures"), "--no-progress"])
    finally:
        proc.terminate()
        proc.wait(timeout=10)
        os.close(slave)
    assert status == 0
    cap = read_capture(tmp_path / "captures" / "fw0.parquet", scene=scene)  # bound to it
    n = round(duration_s / scene.sample_period_s)
    seq = cap.column("seq").astype(np.int64)
    assert len(cap) == n and np.array_equal(seq, seq[0] + np.arange(n))
    assert cap.source == "device" and cap.info["device"]["firmware"] == "hapfid-fw/1.0 host-sim"
    assert cap.sample_period_s == scene.sample_period_s
    assert cap.info["link"]["crc_errors"] == 0 and cap.info["link"]["dropped"] == 0
    np.testing.assert_allclose(cap.column("time_s"), (seq - seq[0]) * scene.sample_period_s,
                               rtol=0, atol=1e-12)
    sim = hapfid.simulate(scene, force=force)
    for col in ("position_m", "force_command_N", "force_exogenous_N"):
        got = cap.column(col)
        # exactly the firmware's values in float32 ...
        np.testing.assert_array_equal(got, trace[col][seq].astype(np.float32))
        # ... which are hapfid.simulate's within float32 rounding (and the 1e-9 law)
        want = sim.column(col)[seq]
        np.testing.assert_allclose(got, want, rtol=F32,
                                   atol=LAW_RTOL * np.max(np.abs(sim.column(col))))


# --- the Hapkit sketch's glue, run on the host against a stand-in for the Arduino calls -----
BOARD = {"rh": 0.090, "rs": 0.073, "rp": 0.004191, "deg_per_count": -0.0107,
         "deg_at_zero": 4.9513, "torque_full_duty": 0.03}  # hapkit3_board.h


@pytest.fixture(scope="module")
def sketch_mock(tmp_path_factory):
    import shutil

    if shutil.which("make") is None or shutil.which("c++") is None:
        pytest.skip("the sketch stand-in needs make and a C++ compiler (c++)")
    out = tmp_path_factory.mktemp("sketch-mock")
    done = subprocess.run(["make", "-C", str(fw.firmware_dir()), "sketch-mock", f"BUILD={out}"],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    return out / "hapkit3_mock"


def test_hapkit_sketch_glue_on_the_host(sketch_mock):
    n = 3000
    done = subprocess.run([str(sketch_mock), str(n)], capture_output=True, check=False)
    assert done.returncode == 0
    log = [line.split() for line in done.stderr.decode().splitlines()]
    counts = np.array([int(v[1]) for v in log if v[0] == "A"], dtype=float)
    duty = np.array([int(v[2]) for v in log if v[0] == "W"][1:])  # the first is setup's 0
    direction = np.array([int(v[2]) for v in log if v[0] == "D" and v[1] == "8"])
    busy = [int(v[2]) for v in log if v[0] == "D" and v[1] == "13"]
    assert busy == [1, 0] * n  # the busy pin frames every tick
    parser = FrameParser()
    cols = parser.feed(done.stdout)
    assert parser.stats.frames == n and parser.stats.info_frames == 3
    assert parser.stats.firmware == "hapfid-fw/1.0 hapkit3"
    assert parser.stats.sample_period_us == 1000 and parser.stats.bytes_skipped == 0
    dt_us = np.diff(cols["time_s"]) * 1e6
    assert np.all(np.abs(dt_us - 1000) <= 14)  # paced by micros() (7 us per call here)
    # position: the calibration line of the counts (setup reads twice, then one per tick)
    deg = BOARD["deg_per_count"] * counts + BOARD["deg_at_zero"]
    x_all = deg * (BOARD["rh"] * 3.14159265358979 / 180.0)
    x, x0 = x_all[2:], x_all[1]
    np.testing.assert_array_equal(cols["position_m"], x.astype(np.float32))
    # the excitation: the scene_config.h chirp, as hapfid draws it
    chirp = {"type": "chirp", "amplitude_N": 1.0, "f_start_hz": 0.1, "f_stop_hz": 25.0}
    f = excitation_force(chirp, 120000, 1e-3, np.random.default_rng(0))[:n]
    np.testing.assert_allclose(cols["force_exogenous_N"], f, rtol=F32, atol=1e-12)
    # the command: the loop's law (K = 50, B = 1, w0 = 125 rad/s), started at the first reading
    a = np.exp(-125.0 * 1e-3)
    v = np.diff(np.concatenate([[x0], x])) / 1e-3
    w = np.zeros(n)
    state = 0.0
    for k in range(n):
        state = a * state + (1.0 - a) * v[k]
        w[k] = state
    u = -(50.0 * x + 1.0 * w)
    np.testing.assert_allclose(cols["force_command_N"], u, rtol=F32, atol=1e-12)
    # the motor: direction and duty of f + u through the board's model, clipped at duty 1
    total = f + u
    want = np.sqrt(np.abs(total) * (BOARD["rp"] / BOARD["rs"] * BOARD["rh"]
                                    / BOARD["torque_full_duty"]))
    assert np.all(np.abs(duty - np.round(np.minimum(want, 1.0) * 255)) <= 1)
    np.testing.assert_array_equal(direction, (total > 0).astype(int))
    np.testing.assert_array_equal(cols["flags"] & 1, (want > 1.0).astype(np.uint16))


def test_sketch_scene_config_is_the_generated_header():
    """The committed scene_config.h is config_header of the Fig. 7a scene with a chirp."""
    scene = hapfid.load_scene(SCENE_FILE).variant("fig07_spring_damper_delay-td00ms")
    scene = scene.with_values({"excitation.type": "chirp"},
                              name="fig07_spring_damper_delay-td00ms-chirp")
    committed = fw.firmware_dir() / "arduino" / "hapfid_hapkit3" / "scene_config.h"
    assert fw.config_header(scene) == committed.read_text()
    with pytest.raises(hapfid.SceneError, match="excitation.type.*'sine' or 'chirp'"):
        fw.config_header(scene.with_values({"excitation.type": "white_noise"}))
    with pytest.raises(hapfid.SceneError, match="excitation.phase.*zero-phase chirps"):
        fw.config_header(scene.with_values({"excitation.phase": "random"}))


def test_device_header_accepts_device_effects_and_checks_the_delay_line():
    scene = hapfid.load_scene(ROOT / "config" / "scenes" / "phantom_open_loop.yaml")
    header = fw.config_header(scene)  # noise describes the device: allowed, not rendered
    assert "#define SCENE_STIFFNESS_N_PER_M 0.0" in header
    assert "#define SCENE_EXCITATION HF_EXCITE_CHIRP" in header
    assert "#define SCENE_SAMPLES 60000UL" in header
    with pytest.raises(hapfid.SceneError, match="does not simulate"):
        fw.host_arguments(scene)
    rendered = fw.rendered_scene(scene)
    assert rendered.effect_names == ("sampling",) and rendered.name == "phantom_open_loop-rendered"
    assert "--plant" in fw.host_arguments(rendered) and fw.rendered_scene(rendered) is rendered
    long = make_scene(K=1.0, delay_s=0.2).with_values({"excitation.type": "sine"})
    with pytest.raises(hapfid.SceneError, match=r"200 samples exceed the device build's delay"):
        fw.config_header(long)
    assert "--delay-samples" in fw.host_arguments(long)  # 200 <= the host build's 4096


AVR_CORE = "/usr/share/arduino/hardware/arduino/avr"
#: Set by .ci/run when the AVR packages are installed: the AVR tests must then run, not skip.
REQUIRE_AVR = "HAPFID_REQUIRE_AVR"


def _avr_missing(reason: str):
    """Skip for lack of the AVR tools, or fail if .ci/run installed them (HAPFID_REQUIRE_AVR)."""
    if os.environ.get(REQUIRE_AVR) == "1":
        pytest.fail(f"{reason}, but {REQUIRE_AVR}=1: .ci/run installed the AVR packages, so "
                    "this test must run")
    pytest.skip(reason)


@pytest.fixture(scope="module")
def avr_build(tmp_path_factory):
    """The Hapkit image for the ATmega328P, and (if libsimavr exists) the simulator to run it."""
    import shutil

    if not (shutil.which("avr-gcc") and shutil.which("make") and os.path.isdir(AVR_CORE)):
        _avr_missing("the AVR build needs avr-gcc, avr-libc and an Arduino AVR core "
                     "(Debian: gcc-avr avr-libc arduino-core-avr)")
    out = tmp_path_factory.mktemp("avr")
    target = "avr-sim" if os.path.isfile("/usr/include/simavr/sim_avr.h") else "avr"
    done = subprocess.run(["make", "-C", str(fw.firmware_dir()), target, f"BUILD={out}",
                           f"AVR_CORE={AVR_CORE}"], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return out, done.stdout


def test_hapkit_sketch_builds_for_the_atmega328p(avr_build):
    """The sketch and core cross-compiled for the board (no IDE): it fits flash and RAM."""
    out, log = avr_build
    sizes = log.splitlines()
    head = next(i for i, line in enumerate(sizes) if line.split()[:3] == ["text", "data", "bss"])
    text, data, bss = (int(v) for v in sizes[head + 1].split()[:3])
    assert text + data <= 32256  # ATmega328P flash less the 512-byte bootloader
    assert data + bss <= 1536  # of 2048 bytes of RAM: at least 512 left for the stack
    assert (out / "avr" / "hapfid_hapkit3.hex").stat().st_size > 0


def test_hapkit_image_keeps_1khz_on_a_simulated_atmega328p(avr_build):
    """The image itself, on simavr: every tick fits its period, the UART carries every frame."""
    out, _ = avr_build
    if not (out / "avr_sim").is_file():
        _avr_missing("running the AVR image needs simavr (Debian: simavr libsimavr-dev)")
    done = subprocess.run([str(out / "avr_sim"), str(out / "avr" / "hapfid_hapkit3.elf"), "0.5"],
                          capture_output=True, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    busy_us = np.array([int(line.split()[1]) for line in done.stderr.decode().splitlines()
                        if line.startswith("busy")]) / 16.0  # cycles at 16 MHz
    parser = FrameParser()
    cols = parser.feed(done.stdout)
    s = parser.stats
    assert s.frames >= 490 and s.bytes_skipped == 0 and s.crc_errors == 0 and s.dropped == 0
    assert s.firmware == "hapfid-fw/1.0 hapkit3" and s.sample_period_us == 1000
    assert busy_us.size >= s.frames - 1 and busy_us.max() < 1000.0  # the chirp tick fits 1 ms
    assert not np.any(cols["flags"] & 0x4)  # no tick started late
    assert np.all(np.abs(np.diff(cols["time_s"]) * 1e6 - 1000) <= 16)  # micros(): 4 us steps
    # the scene_config.h chirp, computed in float32 on the AVR
    chirp = {"type": "chirp", "amplitude_N": 1.0, "f_start_hz": 0.1, "f_stop_hz": 25.0}
    f = excitation_force(chirp, 120000, 1e-3, np.random.default_rng(0))[cols["seq"]]
    np.testing.assert_allclose(cols["force_exogenous_N"], f, rtol=0, atol=1e-5)
    # the command: the law of the positions it measured (float32 on the AVR, float64 here)
    x = cols["position_m"]
    a = np.exp(-125.0 * 1e-3)
    v = np.diff(x, prepend=x[0]) / 1e-3  # setup() primes the difference with the first reading
    w = signal_lfilter([1 - a], [1, -a], v)
    u = -(50.0 * x + 1.0 * w)
    np.testing.assert_allclose(cols["force_command_N"][1:], u[1:], rtol=0,
                               atol=1e-4 * np.max(np.abs(u)))


def test_missing_avr_tools_fail_where_ci_installed_them(monkeypatch):
    monkeypatch.setenv(REQUIRE_AVR, "1")
    with pytest.raises(pytest.fail.Exception, match="installed the AVR packages"):
        _avr_missing("the AVR build needs avr-gcc")
    monkeypatch.delenv(REQUIRE_AVR)
    with pytest.raises(pytest.skip.Exception, match="needs avr-gcc"):
        _avr_missing("the AVR build needs avr-gcc")


def test_a_failing_build_names_the_compiler_error(tmp_path):
    import shutil

    src = tmp_path / "firmware"
    shutil.copytree(fw.firmware_dir(), src, ignore=shutil.ignore_patterns("build"))
    loop = src / "src" / "hf_loop.c"
    loop.write_text(loop.read_text().replace("hf_real v, y, u;", "hf_real v, y, u, unused;"))
    with pytest.raises(fw.FirmwareBuildError, match="unused variable .unused."):
        fw.build_host(tmp_path / "build", src)
