"""A lab's display in the workflow, as a new user drives it (issue 32).

In a temporary copy of the workflow (the project) with a lab's scene file outside it: the
device captured by ``snakemake capture_device`` from the reference firmware's host build
(``hf_host``) streaming over a pty, then estimated by ``snakemake displays``; no device
answering; and the CLI run from a folder outside the project writing where the workflow
reads, an emulated run left out of the pool.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tty
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from conftest import ROOT

import hapfid
from hapfid import read_capture
from hapfid.capture import firmware as fw
from hapfid.provenance import read_parquet_provenance

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(fw.find_compiler() is None, reason="the firmware's host build needs cc"),
    pytest.mark.xdist_group("lab"),  # one project, used in order
]
SNAKEMAKE = [sys.executable, "-m", "snakemake"]
HAPFID = [sys.executable, "-m", "hapfid"]
#: The issue's display: m 0.12 kg, b 0.03, a 400 N/m wall with 0.8 N s/m, 1 kHz, 1 ms of
#: delay, a 25 Hz velocity filter; a chirp the firmware generates itself.
SCENE = """\
name: mydisp
description: A Hapkit-like display of a lab's own (issue 32)
device: {mass_kg: 0.12, damping_Ns_per_m: 0.03}
environment: {type: spring_damper, stiffness_N_per_m: 400.0, damping_Ns_per_m: 0.8}
render: {sample_period_s: 0.001}
effects:
  sampling: {}
  velocity_filter: {cutoff_hz: 25.0}
  delay: {delay_s: 0.001}
excitation: {type: chirp, amplitude_N: 0.5, duration_s: 8.0, f_start_hz: 0.5, f_stop_hz: 25.0,
             seed: 5}
band: {omega_min_rad_s: 3.0, omega_max_rad_s: 150.0}
"""


def _run(cmd, cwd, **env):
    return subprocess.run(cmd, cwd=cwd, env={**os.environ, "SOURCE_DATE_EPOCH": "0", **env},
                          capture_output=True, text=True, timeout=900)


def _set_device(work: Path, **device) -> None:
    path = work / "config" / "config.yaml"
    config = yaml.safe_load(path.read_text())
    config["device"].update(device)
    path.write_text(yaml.safe_dump(config, sort_keys=False))


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """(project, scene file outside it, a folder outside both)."""
    work = tmp_path_factory.mktemp("project")
    for name in ("Snakefile", "workflow", "scripts", "config", "profiles"):
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, work / name, symlinks=True)
        else:
            shutil.copy(src, work / name)
    link = work / "workflow" / "schemas" / "scene.schema.yaml"
    if link.is_symlink():
        link.unlink()
        shutil.copy(ROOT / "src" / "hapfid" / "schemas" / "scene.schema.yaml", link)
    outside = tmp_path_factory.mktemp("lab")
    scene_file = outside / "mydisp.yaml"
    scene_file.write_text(SCENE)
    config = yaml.safe_load((work / "config" / "config.yaml").read_text())
    config["displays"].update(scenes=[str(scene_file)], n_points=200, models=["continuous"])
    config["displays"]["characterize"]["n_points"] = 300
    config["device"].update(scenes=[{"scene": str(scene_file)}], runs=1, silent_timeout_s=1.0)
    (work / "config" / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    elsewhere = tmp_path_factory.mktemp("elsewhere")
    return work, scene_file, elsewhere


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    return fw.build_host(tmp_path_factory.mktemp("fw"))


def _excite(scene) -> str:
    e = scene.excitation
    return f"chirp:{e['amplitude_N']!r}:{e['f_start_hz']!r}:{e['f_stop_hz']!r}:" \
           f"{e['duration_s']!r}"


def test_no_device_answering_says_so_in_one_line_and_writes_nothing(lab):
    work, _, _ = lab
    captures = work / "data" / "captures" / "mydisp"
    _set_device(work, port=str(work / "no-such-port"))
    run = _run([*SNAKEMAKE, "capture_device", "--cores", "1"], work)
    assert run.returncode == 0, run.stderr[-3000:]
    lines = [s for s in run.stderr.splitlines() if s.startswith("capture_device:")]
    assert len(lines) == 1 and "no device: " in lines[0] and "cannot open the port" in lines[0]
    assert lines[0].endswith("no device runs captured; the simulated runs stand")
    # a port that opens but on which nothing streams
    master, slave = os.openpty()
    tty.setraw(slave)
    try:
        _set_device(work, port=os.ttyname(slave))
        run = _run([*SNAKEMAKE, "capture_device", "--cores", "1"], work)
    finally:
        os.close(master)
        os.close(slave)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "no device answering on /dev/pts/" in run.stderr
    assert "nothing received in 1 s: no device runs captured" in run.stderr
    assert not captures.exists() or list(captures.iterdir()) == []  # no journal left either
    # a plain run never captures: capture_device is not among its jobs
    dry = _run([*SNAKEMAKE, "-n"], work)
    assert dry.returncode == 0 and "capture_device" not in dry.stdout + dry.stderr


def test_capture_device_records_the_host_firmware_and_displays_estimates_it(lab, host):
    work, scene_file, _ = lab
    scene = hapfid.load_scene(scene_file)
    master, slave = os.openpty()
    tty.setraw(slave)
    # the firmware streams from power-up at its own rate, its chirp generated on the "board"
    proc = subprocess.Popen(
        [str(host.host), *fw.host_arguments(fw.rendered_scene(scene)), "--excite",
         _excite(scene), "--samples", "100000", "--realtime"],
        stdout=master, stderr=subprocess.PIPE)
    os.close(master)
    try:
        _set_device(work, port=os.ttyname(slave))
        run = _run([*SNAKEMAKE, "capture_device", "--cores", "1"], work)
        assert run.returncode == 0, run.stderr[-3000:]
        again = _run([*SNAKEMAKE, "capture_device", "--cores", "1"], work)
    finally:
        proc.terminate()
        proc.wait(timeout=10)
        os.close(slave)
    assert "mydisp: wrote " in run.stderr and "0 bad frames (CRC)" in run.stderr
    assert "capture_device: 1 run(s) recorded, 0 already there" in run.stderr
    assert "dev0.parquet is there: kept" in again.stderr  # never re-captured, never replaced
    path = work / "data" / "captures" / "mydisp" / "dev0.parquet"
    cap = read_capture(path, scene=scene)
    n = round(8.0 / 1e-3)
    assert len(cap) == n and cap.source == "device"
    assert cap.info["device"]["firmware"] == "hapfid-fw/1.0 host-sim"
    assert cap.info["link"]["crc_errors"] == 0 and cap.info["link"]["dropped"] == 0
    assert cap.metadata["rule"] == "snakemake capture_device"
    assert sorted(p.name for p in path.parent.iterdir()) == ["dev0.parquet"]
    # every sample from the first one heard, and the device's chirp is the scene's
    seq = cap.column("seq").astype(int)
    np.testing.assert_array_equal(seq, seq[0] + np.arange(n))
    from hapfid.simulation import excitation_force

    want = excitation_force(scene.excitation, n, 1e-3, np.random.default_rng(0))
    sweep = seq < n  # the firmware sweeps over the scene's duration from its power-up
    np.testing.assert_allclose(cap.column("force_exogenous_N")[sweep], want[seq[sweep]],
                               rtol=0, atol=1e-6)
    # the next invocation estimates it, and draws it over its theory
    out = work / "results" / "displays" / "mydisp"
    run = _run([*SNAKEMAKE, str(out.relative_to(work) / "measured_mydisp.pdf"), "--cores", "2"],
               work)
    assert run.returncode == 0, run.stderr[-3000:]
    for name in ("measured_mydisp.pdf", "measured_mydisp.png", "estimates/mydisp.parquet"):
        assert (out / name).stat().st_size > 100
    inputs = read_parquet_provenance(out / "estimates" / "mydisp.parquet")["inputs"]["captures"]
    assert [Path(i["path"]).name for i in inputs] == ["dev0.parquet"]
    table = pd.read_csv(out / "measured_vs_theory_mydisp.csv").set_index("quantity")
    es = table.loc["ES in band"]
    assert abs(es["difference"]) < 0.01 * abs(es["theory"])  # measured ES within 1 % of theory


def test_cli_from_outside_the_project_writes_where_the_workflow_reads(lab):
    work, scene_file, elsewhere = lab
    env = {"HAPFID_ROOT": str(work)}
    run = _run([*HAPFID, "capture", "--scene", str(scene_file), "--simulate"], elsewhere, **env)
    assert run.returncode == 0, run.stderr
    folder = work / "data" / "captures" / "mydisp"
    assert f"project: {work} ($HAPFID_ROOT)" in run.stderr
    assert f"into {folder / 'clisim0.parquet'}" in run.stderr
    run = _run([*HAPFID, "capture", "--scene", str(scene_file), "--emulate", "--duration", "2",
                "--no-progress"], elsewhere, **env)
    assert run.returncode == 0, run.stderr
    assert (folder / "emu0.parquet").is_file()
    # the nearest folder up with config/config.yaml, from inside the project, needs no variable
    inside = work / "notes" / "day1"
    inside.mkdir(parents=True)
    run = _run([*HAPFID, "theory", str(scene_file)], inside)
    assert run.returncode == 0, run.stderr
    theory = work / "results" / "displays" / "mydisp" / "theory.pdf"
    assert f"project: {work} (found above the current folder)" in run.stderr
    assert str(theory) in run.stdout.splitlines()
    assert not list(elsewhere.iterdir()) and not (inside / "results").exists()
    # the workflow pools the simulated and the device run, never the emulated one
    run = _run([*SNAKEMAKE, "displays", "--cores", "2"], work)
    assert run.returncode == 0, run.stderr[-3000:]
    record = read_parquet_provenance(work / "results" / "displays" / "mydisp" / "estimates" /
                                     "mydisp.parquet")
    names = sorted(Path(i["path"]).name for i in record["inputs"]["captures"])
    assert "emu0.parquet" not in names and "clisim0.parquet" in names
    # and the CLI estimates the same captures of the project by scene
    run = _run([*HAPFID, "estimate", "--scene", str(scene_file), "-o", str(elsewhere / "est")],
               elsewhere, **env)
    assert run.returncode == 0, run.stderr
    assert f"mydisp: {len(names)} capture(s) in {folder}/" in run.stderr


def test_displays_says_which_conditions_have_no_captures(lab, tmp_path):
    work, _, _ = lab
    other = tmp_path / "empty.yaml"
    other.write_text(SCENE.replace("name: mydisp", "name: emptydisp"))
    path = work / "config" / "config.yaml"
    before = path.read_text()
    config = yaml.safe_load(before)
    config["displays"]["scenes"].append(str(other))
    path.write_text(yaml.safe_dump(config, sort_keys=False))
    try:
        dry = _run([*SNAKEMAKE, "displays", "-n"], work)
    finally:
        path.write_text(before)
    assert dry.returncode == 0, dry.stderr[-3000:]
    assert "emptydisp: 0 captures in data/captures/emptydisp/ — estimate skipped" in dry.stderr
    assert "mydisp: 0 captures" not in dry.stderr
