"""Importing a lab's CSV and MATLAB logs as validated captures with provenance."""

from __future__ import annotations

import hashlib
import re

import numpy as np
import pandas as pd
import pytest
from conftest import ROOT
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import io

import hapfid
from hapfid import CaptureError, read_capture
from hapfid.capture.importer import import_log, parse_pairs

SCENE_FILE = ROOT / "config" / "scenes" / "fig07_spring_damper_delay.yaml"
VARIANT = "fig07_spring_damper_delay-td05ms"
MAP = {"time": "t_ms", "position": "x_mm", "force": "f_mN", "command": "u_N"}
UNITS = {"time": "ms", "position": "mm", "force": "mN"}


@pytest.fixture(scope="module")
def sim():
    scene = hapfid.load_scene(SCENE_FILE).variant(VARIANT)
    return hapfid.simulate(scene, duration_s=2.0, seed=3)


def _lab_table(sim, offset_ms=5000.0):
    """The run as a lab's logger might store it: its own names and units, a clock offset."""
    d = sim.data
    return pd.DataFrame({
        "t_ms": d["time_s"] * 1e3 + offset_ms,
        "x_mm": d["position_m"] * 1e3,
        "f_mN": d["force_exogenous_N"] * 1e3,
        "u_N": d["force_command_N"],
        "temp_C": 21.0,
    })


def _write_csv(table, path):
    table.to_csv(path, index=False, float_format="%.17g")
    return path


def _assert_same_run(cap, sim):
    for col, rtol in (("position_m", 1e-12), ("force_exogenous_N", 1e-12),
                      ("force_command_N", 0)):
        np.testing.assert_allclose(cap.column(col), sim.column(col), rtol=rtol,
                                   atol=1e-15 * np.max(np.abs(sim.column(col))))
    np.testing.assert_array_equal(cap.column("seq"), np.arange(len(sim)))
    np.testing.assert_allclose(cap.column("time_s"), sim.column("time_s"), rtol=0, atol=1e-9)


def test_csv_log_becomes_a_capture_with_provenance(sim, tmp_path):
    src = _write_csv(_lab_table(sim), tmp_path / "lab run 1.csv")
    out = import_log(src, SCENE_FILE, MAP, UNITS, tmp_path / "caps", variant="td05ms")
    assert out == tmp_path / "caps" / "import-lab_run_1.parquet"
    cap = read_capture(out)
    _assert_same_run(cap, sim)
    info = cap.info
    assert info["source"] == "device" and info["scene_name"] == VARIANT
    assert info["sample_period_s"] == 1e-3 and cap.scene.delay_s == 0.005
    imp = info["import"]
    assert imp["sha256"] == hashlib.sha256(src.read_bytes()).hexdigest()
    assert imp["mapping"] == {"time_s": "t_ms", "position_m": "x_mm",
                              "force_exogenous_N": "f_mN", "force_command_N": "u_N"}
    assert imp["units"] == {"time_s": "ms", "position_m": "mm", "force_exogenous_N": "mN",
                            "force_command_N": "N"}
    assert cap.metadata["rule"] == "hapfid import"
    # bound to its scene like a recorded capture (and refused for another one)
    scene = hapfid.load_scene(SCENE_FILE)
    read_capture(out, scene=scene.variant(VARIANT))
    with pytest.raises(CaptureError):
        read_capture(out, scene=scene.variant("fig07_spring_damper_delay-td10ms"))
    # an imported capture is analysed like any other: the same estimate as the simulated run
    omega = np.geomspace(10.0, 300.0, 30)
    fr = hapfid.estimate_impedance(cap, omega=omega)
    ref = hapfid.estimate_impedance(sim, omega=omega)
    assert fr.trusted.any()
    np.testing.assert_array_equal(fr.trusted, ref.trusted)
    np.testing.assert_allclose(fr.Z[fr.trusted], ref.Z[fr.trusted], rtol=1e-9)
    # never over an existing capture
    with pytest.raises(CaptureError, match="never overwritten"):
        import_log(src, SCENE_FILE, MAP, UNITS, tmp_path / "caps", variant="td05ms")
    # nor under a name of the workflow's simulated runs
    with pytest.raises(CaptureError, match="reserved for the workflow's simulated runs"):
        import_log(src, SCENE_FILE, MAP, UNITS, tmp_path / "caps", variant="td05ms", run="sim3")
    assert not (tmp_path / "caps" / "sim3.parquet").exists()
    # nor under an emulator's (an imported log is a device's data)
    with pytest.raises(CaptureError, match="reserved for the device emulator's runs"):
        import_log(src, SCENE_FILE, MAP, UNITS, tmp_path / "caps", variant="td05ms", run="emu0")


def test_mat_log_struct_fields_and_matrix_columns(sim, tmp_path):
    table = _lab_table(sim)
    struct = {"t": table["t_ms"].to_numpy(), "x": table["x_mm"].to_numpy(),
              "f": table["f_mN"].to_numpy()}
    matrix = np.column_stack([table["temp_C"], table["u_N"]])
    src = tmp_path / "lab.mat"
    io.savemat(src, {"log": {"meta": {"rate": 1000.0}, **struct}, "data": matrix})
    mapping = {"time": "log.t", "position": "log.x", "force": "log.f", "command": "data(:,2)"}
    out = import_log(src, SCENE_FILE, mapping, UNITS, tmp_path, variant="td05ms")
    cap = read_capture(out)
    _assert_same_run(cap, sim)
    assert cap.info["import"]["format"] == "mat"
    assert cap.info["import"]["mapping"]["force_command_N"] == "data(:,2)"
    with pytest.raises(CaptureError, match=r"data has shape \(2000, 2\); MATLAB columns count"):
        import_log(src, SCENE_FILE, {**mapping, "command": "data(:,3)"}, UNITS, tmp_path,
                   variant="td05ms", run="bad")
    with pytest.raises(CaptureError, match=r"no variable or field 'log.q'.*\['f', 'meta', 't'"):
        import_log(src, SCENE_FILE, {**mapping, "force": "log.q"}, UNITS, tmp_path,
                   variant="td05ms", run="bad")


def _refusal(sim, tmp_path, edit, **kwargs):
    table = _lab_table(sim)
    table = edit(table)
    src = _write_csv(table, tmp_path / "log.csv")
    folder = tmp_path / "out"
    with pytest.raises(CaptureError) as err:
        import_log(src, SCENE_FILE, kwargs.pop("mapping", MAP), kwargs.pop("units", UNITS),
                   folder, variant="td05ms", **kwargs)
    # nothing is left behind, and the message names the source file
    assert not folder.exists() or not any(folder.iterdir())
    assert str(src) in str(err.value)
    return str(err.value)


def _nan_position(t):
    t.loc[17, "x_mm"] = np.nan
    return t


def _time_back(t):
    t.loc[100, "t_ms"] = t.loc[98, "t_ms"]
    return t


def _drop_rows(t):
    return t.drop(index=[500, 501]).reset_index(drop=True)


def _double_period(t):
    t["t_ms"] = t["t_ms"] * 2
    return t


@pytest.mark.parametrize(
    ("edit", "kwargs", "match"),
    [
        (_nan_position, {}, r"column 'x_mm' \(mapped to position_m\) has 1 NaN/inf value\(s\), "
                            r"first at data row 18"),
        (_time_back, {}, r"does not increase at row 100"),
        (_drop_rows, {}, r"2 lost frame\(s\) in 1 gap"),
        (_double_period, {}, r"median time step is 0.002 s \('t_ms' in ms\) but the sample "
                             r"period is 0.001 s"),
        (_double_period, {"mapping": {**MAP, "seq": "x_mm"}},
         r"not whole numbers"),
        (lambda t: t, {"units": {**UNITS, "time": "s"}}, r"median time step is 1 s"),
        (lambda t: t.drop(columns="u_N"), {}, r"no column 'u_N' \(mapped to command\).*'x_mm'"),
        (lambda t: t.assign(x_mm=t["x_mm"].astype(str).where(t.index != 3, "oops")), {},
         r"column 'x_mm' \(mapped to position\) has 1 non-numeric value.*'oops' at data row 4"),
        (lambda t: t, {"units": {**UNITS, "position": "furlong"}},
         r"position='furlong' is not a length unit \(known: m, cm, mm, um, in"),
        (lambda t: t, {"mapping": {k: v for k, v in MAP.items() if k != "command"}},
         r"\['command'\] not mapped"),
    ],
    ids=["nan", "time_back", "gap", "wrong_period", "seq_not_whole", "wrong_time_unit",
         "missing_column", "not_numeric", "unknown_unit", "unmapped"],
)
def test_refuses_what_the_capture_validation_refuses(sim, tmp_path, edit, kwargs, match):
    assert re.search(match, _refusal(sim, tmp_path, edit, **kwargs))


def test_gaps_allowed_on_request_and_constant_command(sim, tmp_path):
    src = _write_csv(_drop_rows(_lab_table(sim)), tmp_path / "gappy.csv")
    out = import_log(src, SCENE_FILE, {**MAP, "command": "0"}, UNITS, tmp_path,
                     variant="td05ms", allow_gaps=True)
    cap = read_capture(out, allow_gaps=True)
    assert len(cap) == len(sim) - 2
    assert set(range(len(sim))) - set(cap.column("seq").tolist()) == {500, 501}
    assert np.all(cap.column("force_command_N") == 0.0)
    assert cap.info["import"]["mapping"]["force_command_N"] == "0"


@settings(max_examples=20, deadline=None)
@given(jitter=st.floats(0.0, 0.12), seed=st.integers(0, 2**16))
def test_clock_jitter_below_an_eighth_sample_keeps_every_sample(sim, tmp_path_factory, jitter,
                                                                 seed):
    """Stamps off by < T/8 each: every step within the validation's T/4, every seq exact."""
    table = _lab_table(sim)
    rng = np.random.default_rng(seed)
    table["t_ms"] += rng.uniform(-jitter, jitter, len(table))  # in ms: fractions of T = 1 ms
    src = _write_csv(table, tmp_path_factory.mktemp("jitter") / "j.csv")
    cap = read_capture(import_log(src, SCENE_FILE, MAP, UNITS, src.parent, variant="td05ms"))
    np.testing.assert_array_equal(cap.column("seq"), np.arange(len(sim)))


def test_parse_pairs_keeps_matlab_columns_whole():
    assert parse_pairs("time=t, position=data(:,2),force=log.f") == {
        "time": "t", "position": "data(:,2)", "force": "log.f"}
    with pytest.raises(CaptureError, match="not key=value"):
        parse_pairs("time")


def test_cli_import(sim, tmp_path, capsys):
    from hapfid.cli import main

    src = _write_csv(_lab_table(sim), tmp_path / "run3.csv")
    args = ["import", str(src), "--scene", str(SCENE_FILE), "--variant", "td05ms",
            "--map", "time=t_ms,position=x_mm,force=f_mN,command=u_N",
            "--units", "time=ms,position=mm,force=mN", "--out-dir", str(tmp_path / "caps")]
    assert main(args) == 0
    assert "imported 2000 samples" in capsys.readouterr().err
    _assert_same_run(read_capture(tmp_path / "caps" / "import-run3.parquet"), sim)
    assert main(args) == 2  # never over an existing capture
    assert "never overwritten" in capsys.readouterr().err
    assert main([*args[:-2], "--units", "time=s", "--run", "r2"]) == 2
    assert "median time step is 1 s" in capsys.readouterr().err
