"""A lab's own display end to end: CLI, library front door, warnings where they are seen."""

from __future__ import annotations

import json
import runpy
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import ROOT, make_scene

import hapfid
from hapfid import display
from hapfid.capture import write_capture
from hapfid.exceptions import CaptureError, CharacterizationWarning, StabilityWarning
from hapfid.theory import closed_loop_impedance, effective_impedances, impedance_function

EXAMPLE = ROOT / "examples" / "my_display.yaml"
HAPFID = [sys.executable, "-m", "hapfid"]


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    """``hapfid ARGS`` run in this process (as the console script does), from ``cwd``."""
    import contextlib
    import io
    import os

    from hapfid.cli import main

    out, err = io.StringIO(), io.StringIO()
    here = os.getcwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(list(args))
            except SystemExit as exc:  # argparse: --help, usage errors
                code = int(exc.code or 0)
    finally:
        os.chdir(here)
    return subprocess.CompletedProcess(args, code, out.getvalue(), err.getvalue())


def _example() -> hapfid.Scene:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StabilityWarning)
        return hapfid.load_scene(EXAMPLE)


def test_help_lists_the_display_commands():
    run = subprocess.run([*HAPFID, "--help"], cwd=ROOT, capture_output=True, text=True,
                         timeout=60)
    assert run.returncode == 0
    for command in ("theory", "characterize", "margin", "estimate"):
        assert command in run.stdout
    assert "-o DIR" in _cli("theory", "--help", cwd=ROOT).stdout


def test_cli_theory_characterize_margin_of_a_scene_outside_config(tmp_path):
    # run from elsewhere, scene given by an absolute path: default outputs under the project,
    # here the current folder (it has a config/config.yaml; hapfid.project)
    (tmp_path / "config").mkdir()
    (tmp_path / "config" / "config.yaml").write_text("release: null\n")
    theory = _cli("theory", str(EXAMPLE), "--model", "both", "--points", "300", cwd=tmp_path)
    assert theory.returncode == 0, theory.stderr
    out = tmp_path / "results" / "displays" / "my_display"
    for ext in ("pdf", "png", "prov.json"):
        assert (out / f"theory.{ext}").stat().st_size > 500
    assert "UNSTABLE" in theory.stderr

    char = _cli("characterize", str(EXAMPLE), "-o", str(tmp_path / "c"), "--points", "300",
                "--weight", "linear", cwd=tmp_path)
    assert char.returncode == 0, char.stderr
    table = pd.read_csv(tmp_path / "c" / "characterization.csv")
    assert table.loc[0, "K_N_per_m"] == pytest.approx(300.0, rel=0.01)
    assert table.loc[0, "M_kg"] == pytest.approx(0.15, rel=0.01)
    assert table.loc[0, "weight"] == "linear"
    assert "Re Z < 0" in char.stderr  # the active display is said, not hidden in B = 0
    data = json.loads((tmp_path / "c" / "characterization.json").read_text())
    assert data["rows"][0]["scene"] == "my_display"

    margin = _cli("margin", str(EXAMPLE), "--json", cwd=tmp_path)
    assert margin.returncode == 0, margin.stderr
    result = json.loads(margin.stdout)
    assert result["stable"] is False
    assert isinstance(result["max_pole_modulus"], float) and result["max_pole_modulus"] > 1.0
    assert result["oracle"]["margin_Ns_per_m"] == pytest.approx(-0.175)
    assert result["largest_delay_s"] == 0.0


def test_cli_refuses_a_bad_scene_naming_the_field(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\ndevice: {mass_kg: -1, damping_Ns_per_m: 0.1}\n"
                   "environment: {type: spring, stiffness_N_per_m: 10}\n")
    run = _cli("margin", str(bad), cwd=tmp_path)
    assert run.returncode == 2
    assert "bad.yaml" in run.stderr and "mass_kg" in run.stderr
    missing = _cli("theory", str(tmp_path / "nope.yaml"), cwd=tmp_path)
    assert missing.returncode == 2 and "not found" in missing.stderr


def test_cli_estimate_of_a_capture_of_the_display(tmp_path):
    stable = _example().with_values({"effects.delay.delay_s": 0.0}, name="my_display_stable")
    capture = tmp_path / "captures" / "run0.parquet"
    write_capture(hapfid.simulate(stable, 20.0), capture)
    run = _cli("estimate", str(capture), "-o", str(tmp_path / "est"), cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    out = tmp_path / "est"
    assert (out / "estimates" / "my_display_stable.parquet").is_file()
    assert (out / "measured_my_display_stable.png").stat().st_size > 1000
    sysid = pd.read_csv(out / "sysid_my_display_stable.csv")
    assert sysid.loc[0, "stiffness_N_per_m"] == pytest.approx(300.0, rel=0.01)
    assert sysid.loc[0, "mass_kg"] == pytest.approx(0.15, rel=0.01)
    table = pd.read_csv(out / "measured_vs_theory_my_display_stable.csv")
    es = table[table["quantity"] == "ES in band"].iloc[0]
    assert es["measured"] == pytest.approx(es["theory"], rel=0.05)


def test_library_front_door_in_three_lines():
    scene = _example()
    fig = hapfid.plots.bode_effective(scene, models=("continuous", "hybrid"), n_points=200)
    assert "UNSTABLE" in fig._suptitle.get_text()
    with pytest.warns(CharacterizationWarning) as caught:
        fits = display.characterize_display(scene, n_points=300)
    assert any("Re Z < 0" in str(w.message) for w in caught)
    assert "Re Z < 0" in fits.loc[0, "warnings"]
    assert fits.loc[0, "K_N_per_m"] == pytest.approx(300.0, rel=0.01)
    assert display.margin_summary(scene, margins=False)["stable"] is False
    w = np.geomspace(1, 100, 50)
    fig2 = hapfid.plots.bode_effective(closed_loop_impedance(scene, w), w, label="Z")
    assert fig2.axes


def test_fit_mbk_warns_when_active_and_not_when_passive():
    w = np.geomspace(1.0, 1000.0, 400)
    passive = 0.1 * 1j * w + 0.5 + 50 / (1j * w)
    with warnings.catch_warnings():
        warnings.simplefilter("error", CharacterizationWarning)
        fit = hapfid.fit_mbk(passive, w)
    assert fit.B_Ns_per_m == pytest.approx(0.5, rel=1e-5)
    active = 0.1 * 1j * w - 0.2 + 50 / (1j * w)
    with pytest.warns(CharacterizationWarning) as caught:
        fit = hapfid.fit_mbk(active, w)
    messages = " ".join(str(c.message) for c in caught)
    assert "Re Z < 0" in messages and "B =" in messages and "bound" in messages
    assert fit.B_Ns_per_m < 1e-6


def test_active_display_reads_its_mass_past_minus_180_degrees():
    scene = _example()
    w = np.geomspace(1.0, 1000.0, 400)
    for model in ("continuous", "hybrid"):
        Z = closed_loop_impedance(scene, w, model)
        eff = effective_impedances(Z, w, evaluate=impedance_function(scene, model))
        high = w > 300
        assert np.all(eff.phase_deg[high] < -180)  # the unwrapped phase has passed -180
        assert set(eff.dominant[high]) == {"EM"}
        assert eff.where_applies("EM", fill=0.0)[high] == pytest.approx(
            np.imag(Z[high]) / w[high])
        assert eff.where_applies("EM", fill=0.0)[-1] == pytest.approx(scene.m, rel=0.01)
        assert set(eff.dominant[w < 10]) == {"ES"}


def test_the_reading_of_every_paper_scene_is_unchanged():
    # the paper's scenes never go below -180 deg: the reading phase is their phase
    for path in sorted((ROOT / "config" / "scenes").glob("*.yaml")):
        scene = hapfid.load_scene(path)
        for _, variant in scene.variants():
            w = variant.omega_grid()
            Z = closed_loop_impedance(variant, w)
            eff = effective_impedances(Z, w, evaluate=impedance_function(variant))
            np.testing.assert_array_equal(eff.reading_phase_deg, eff.phase_deg)


def test_simulate_warns_and_write_capture_refuses_a_diverging_run(tmp_path):
    scene = make_scene(m=1e-4, K=50.0, B=1.0, cutoff_rad_s=None)
    with pytest.warns(StabilityWarning, match=r"\|z\| = .*hapfid margin"):
        capture = hapfid.simulate(scene, 15.0)
    assert not np.all(np.isfinite(capture.data["position_m"]))
    with pytest.raises(CaptureError, match="NaN or infinite.*hapfid margin"):
        write_capture(capture, tmp_path / "x.parquet")
    assert not (tmp_path / "x.parquet").exists()


def test_simulate_is_silent_for_a_stable_display():
    with warnings.catch_warnings():
        warnings.simplefilter("error", StabilityWarning)
        hapfid.simulate(make_scene(), 1.0)


def test_example_script_runs(tmp_path):
    result = runpy.run_path(str(ROOT / "examples" / "your_own_display.py"))["main"](
        tmp_path, 30.0)
    assert result["margin"]["stable"] is False
    assert any("Re Z < 0" in m for m in result["fit_warnings"])
    assert (tmp_path / "my_display_theory.png").stat().st_size > 1000
    sysid = result["sysid"]
    assert sysid.loc[0, "stiffness_N_per_m"] == pytest.approx(300.0, rel=0.01)


def test_rule_scripts_print_stability_warnings_on_the_console(tmp_path, capfd):
    import types

    from hapfid.rulescript import run

    log = tmp_path / "rule.log"
    smk = types.SimpleNamespace(rule="capture_simulated_x", input={}, output={}, params={},
                                wildcards={}, config={}, log=[str(log)])
    saved = sys.stderr, warnings.showwarning

    def main(rule):
        with warnings.catch_warnings():
            warnings.simplefilter("always", StabilityWarning)
            warnings.warn("x is unstable", StabilityWarning, stacklevel=1)

    try:
        with pytest.warns(StabilityWarning, match="x is unstable"):
            run(main, smk)
        sys.stderr.flush()
    finally:
        sys.stderr.close()
        sys.stderr, warnings.showwarning = saved
    # (the log gets it through the usual showwarning, which pytest records instead here)
    assert "WARNING (capture_simulated_x): x is unstable" in capfd.readouterr().err


def test_margin_json_gives_one_object_per_variant():
    # decision 0151: each variant's poles beside its own modulus and margins
    scene = hapfid.load_scene("config/scenes/fig04b_damper_delay.yaml")
    summary = display.margin_summary(scene, margins=False)
    # (variants without ids are named by their labels)
    assert "poles" not in summary and list(summary["variants"]) == [label for label, _ in
                                                                  scene.variants()]
    for name, report in summary["variants"].items():
        top = max(abs(complex(re, im)) for re, im in report["poles"])
        assert report["max_pole_modulus"] == pytest.approx(top, rel=1e-15), name
    assert summary["max_pole_modulus"] == max(r["max_pole_modulus"]
                                              for r in summary["variants"].values())
    assert summary["stable"] == all(r["stable"] for r in summary["variants"].values())


@pytest.mark.parametrize("K, stable", [(300.0, True), (300.0 * 40, False)])
def test_lowest_cutoff_without_a_damper_is_any_or_none(K, stable):
    # decision 0032: B = 0, the filter acts on nothing: 0.0 ("any") if stable, None if not
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = make_scene(env="spring", K=K, m=0.15, b=0.2, T=5e-4, cutoff_rad_s=100.0)
    report = hapfid.stability_report(scene)
    assert report.stable is stable
    d = report.to_dict()
    if stable:
        assert d["lowest_cutoff_rad_s"] == 0.0 and d["lowest_cutoff_hz"] == 0.0
        assert "cut-off: any" in report.format()
    else:
        assert d["lowest_cutoff_rad_s"] is None and d["lowest_cutoff_hz"] is None
        assert "B = 0, the filter acts on no virtual damper" in report.format()
