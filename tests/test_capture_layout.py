"""Capture layout: sim<N> names belong to the workflow's simulated runs, nobody else's."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from conftest import ROOT

from hapfid import load_scene
from hapfid.capture import read_capture, simulate_run
from hapfid.capture.layout import (
    capture_files,
    capture_plan,
    check_run_name,
    folder_captures,
    not_made_by_workflow,
    scene_name,
    variant_names,
)
from hapfid.cli import main
from hapfid.provenance import file_sha256, provenance_record

SCENE_FILE = ROOT / "config" / "scenes" / "phantom_open_loop.yaml"
CONFIG = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())


@pytest.mark.parametrize("path", sorted((ROOT / "config" / "scenes").glob("*.yaml")),
                         ids=lambda p: p.stem)
def test_variant_names_read_from_yaml_match_the_validated_scene(path):
    scene = load_scene(path)
    assert variant_names(path) == [s.name for _, s in scene.variants()]
    assert scene_name(path) == scene.name


@pytest.mark.parametrize("run", ["sim0", "sim5", "sim123"])
def test_reserved_run_names_are_refused(run):
    with pytest.raises(ValueError, match="reserved for the workflow's simulated runs"):
        check_run_name(run)


@pytest.mark.parametrize("run", ["dev0", "clisim3", "sim", "simulated0", "sim5b", "lab-2026"])
def test_other_run_names_are_allowed(run):
    assert check_run_name(run) == run


@pytest.mark.parametrize("run", ["", "../x", "a/b", ".hidden"])
def test_run_names_that_are_not_plain_file_names_are_refused(run):
    with pytest.raises(ValueError, match="plain file name"):
        check_run_name(run)


def test_cli_refuses_a_reserved_run_name_and_writes_nothing(tmp_path, capsys):
    args = ["capture", "--scene", str(SCENE_FILE), "--simulate", "--duration", "1",
            "--out-dir", str(tmp_path), "--run", "sim5"]
    assert main(args) == 2
    assert "reserved for the workflow's simulated runs" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_capture_files_are_the_configured_runs_plus_device_captures(tmp_path):
    plan = capture_plan([{"scene": str(SCENE_FILE), "runs": 2}])
    folder = tmp_path / "phantom_open_loop"
    folder.mkdir()
    for name in ("dev0.parquet", "sim1.parquet", "sim7.parquet", ".dev1.parquet.tmp", "a.csv"):
        (folder / name).write_bytes(b"")
    # sim7 is beyond the configured runs: neither an input nor an output of the workflow
    assert capture_files("phantom_open_loop", plan, tmp_path) == [
        str(folder / "dev0.parquet"), str(folder / "sim0.parquet"), str(folder / "sim1.parquet")]


@pytest.mark.parametrize("run", ["emu0", "emu12"])
def test_emulated_run_names_belong_to_the_emulator(run):
    with pytest.raises(ValueError, match="reserved for the device emulator's runs"):
        check_run_name(run)
    assert check_run_name(run, emulated=True) == run
    for other in ("dev0", "emu", "emu1b", "lab"):
        with pytest.raises(ValueError, match="an emulated run is named emu<N>"):
            check_run_name(other, emulated=True)


def test_emulated_runs_are_not_pooled_unless_asked(tmp_path):
    plan = capture_plan([{"scene": str(SCENE_FILE), "runs": 1}])
    folder = tmp_path / "phantom_open_loop"
    folder.mkdir()
    for name in ("dev0.parquet", "emu0.parquet", "emu1.parquet", "emulated.parquet"):
        (folder / name).write_bytes(b"")
    sim0, dev0, emulated = (str(folder / f"{n}.parquet") for n in ("sim0", "dev0", "emulated"))
    emu = [str(folder / "emu0.parquet"), str(folder / "emu1.parquet")]
    assert capture_files("phantom_open_loop", plan, tmp_path) == [dev0, emulated, sim0]
    assert capture_files("phantom_open_loop", plan, tmp_path, pool_emulated=True) == sorted(
        [dev0, emulated, sim0, *emu])
    assert folder_captures("phantom_open_loop", tmp_path) == [dev0, emulated]
    assert folder_captures("phantom_open_loop", tmp_path, pool_emulated=True) == sorted(
        [dev0, *emu, emulated])
    assert folder_captures("nothing_here", tmp_path) == []


def test_cli_emulated_run_is_emu_n_with_source_emulator(tmp_path, capsys):
    args = ["capture", "--scene", str(SCENE_FILE), "--emulate", "--duration", "0.3",
            "--out-dir", str(tmp_path), "--no-progress"]
    assert main(args) == 0
    assert "emu0: an emulated run (source: emulator), never pooled" in capsys.readouterr().err
    cap = read_capture(tmp_path / "emu0.parquet")
    assert cap.source == "emulator" and cap.info["run"] == "emu0"
    assert cap.info["device"]["emulator"] is True
    assert main([*args, "--run", "dev3"]) == 2  # an emulated run is never named like a device's
    assert "an emulated run is named emu<N>" in capsys.readouterr().err
    assert main(args) == 0 and (tmp_path / "emu1.parquet").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["emu0.parquet", "emu1.parquet"]


def test_the_plan_names_every_configured_variant():
    plan = capture_plan(CONFIG["capture"]["scenes"])
    for entry in CONFIG["capture"]["scenes"]:
        for _, variant in load_scene(entry["scene"]).variants():
            assert plan[variant.name] == (entry["scene"], entry["runs"])


def test_a_device_capture_is_foreign_to_the_workflow(tmp_path):
    ours = tmp_path / "sim0.parquet"
    simulate_run(SCENE_FILE, "phantom_open_loop", 0, ours, rule="capture_simulated_x",
                 duration_s=0.2)
    theirs = tmp_path / "sim1.parquet"
    capture = read_capture(ours)
    capture.info["source"] = "device"
    from hapfid.capture import write_capture

    write_capture(capture, theirs, provenance=provenance_record(rule="hapfid capture"))
    garbage = tmp_path / "sim2.parquet"
    garbage.write_bytes(b"not parquet")
    foreign = not_made_by_workflow([ours, theirs, garbage, tmp_path / "sim3.parquet"])
    assert [line.split(" ")[0] for line in foreign] == [str(theirs), str(garbage)]
    assert "source: device" in foreign[0]


# --- the workflow never writes over a capture it did not make (issue 12, item 1) -----------
SNAKEMAKE = Path(sys.executable).with_name("snakemake")
CAPTURE_RULE = "capture_simulated_phantom_open_loop"


def _smk(tree: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(SNAKEMAKE), "--cores", "1", *args], cwd=tree,
                          capture_output=True, text=True, timeout=300)


@pytest.fixture
def capture_tree(tmp_path: Path) -> Path:
    for name in ("Snakefile", "workflow", "scripts", "config", "profiles"):
        src = ROOT / name
        (shutil.copytree if src.is_dir() else shutil.copy)(src, tmp_path / name)
    config = yaml.safe_load((tmp_path / "config" / "config.yaml").read_text())
    config["release"] = "capturetest"
    config["capture"]["scenes"] = [{"scene": "config/scenes/phantom_open_loop.yaml", "runs": 2}]
    (tmp_path / "config" / "config.yaml").write_text(yaml.safe_dump(config))
    scene = yaml.safe_load(SCENE_FILE.read_text())
    scene["excitation"]["duration_s"] = 2.0  # short runs: this test is about files, not data
    (tmp_path / "config" / "scenes" / "phantom_open_loop.yaml").write_text(yaml.safe_dump(scene))
    res = _smk(tmp_path, CAPTURE_RULE)
    assert res.returncode == 0, res.stderr[-3000:]
    return tmp_path


def _device_capture(tree: Path, name: str) -> Path:
    folder = tree / "data" / "captures" / "phantom_open_loop"
    capture = read_capture(folder / "sim0.parquet")
    capture.info["source"] = "device"
    from hapfid.capture import write_capture

    path = folder / f"{name}.parquet"
    path.unlink(missing_ok=True)
    write_capture(capture, path, provenance=provenance_record(rule="hapfid capture"))
    return path


def _edit_scene(tree: Path) -> None:
    # a content change (Snakemake ignores a bare touch of a small file whose checksum it has)
    scene = tree / "config" / "scenes" / "phantom_open_loop.yaml"
    scene.write_text(scene.read_text() + "\n# edited: the simulated runs are remade\n")


@pytest.mark.slow
def test_a_device_capture_beyond_the_configured_runs_is_never_resimulated(capture_tree):
    device = _device_capture(capture_tree, "sim5")
    before = file_sha256(device)
    _edit_scene(capture_tree)
    res = _smk(capture_tree, "capture_all")
    assert res.returncode == 0, res.stderr[-3000:]
    assert file_sha256(device) == before
    assert read_capture(device).source == "device"


@pytest.mark.slow
def test_a_device_capture_under_a_configured_run_name_is_refused_not_replaced(capture_tree):
    device = _device_capture(capture_tree, "sim1")
    before = file_sha256(device)
    _edit_scene(capture_tree)
    res = _smk(capture_tree, "capture_all")
    assert res.returncode != 0
    assert "refusing to simulate over captures the workflow did not make" in res.stdout + res.stderr
    assert "sim1.parquet (source: device" in res.stdout + res.stderr
    assert file_sha256(device) == before


def test_the_workflow_simulates_the_same_bytes_whenever_it_runs(tmp_path, monkeypatch):
    # no creation or start time in a simulated run: the release is byte-reproducible
    runs = []
    for epoch in ("1000", "2000"):
        monkeypatch.setenv("SOURCE_DATE_EPOCH", epoch)
        path = tmp_path / f"sim{epoch}.parquet"
        simulate_run(SCENE_FILE, "phantom_open_loop", 0, path, rule="capture_simulated_x",
                     duration_s=0.2)
        runs.append(path.read_bytes())
    assert runs[0] == runs[1]
