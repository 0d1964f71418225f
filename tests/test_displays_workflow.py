"""`snakemake displays` in a temporary copy: a lab's displays, the paper's release untouched."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
import yaml
from conftest import ROOT

import hapfid
from hapfid.capture import write_capture
from hapfid.provenance import file_sha256

SNAKEMAKE = [sys.executable, "-m", "snakemake"]
pytestmark = pytest.mark.slow

STABLE = """\
name: lab_stable
device: {mass_kg: 0.15, damping_Ns_per_m: 0.2}
environment: {type: spring_damper, stiffness_N_per_m: 300.0, damping_Ns_per_m: 0.5}
render: {sample_period_s: 0.0005}
effects:
  sampling: {}
  velocity_filter: {cutoff_hz: 30.0}
excitation: {type: white_noise, amplitude_N: 1.0, duration_s: 20.0, seed: 3}
band: {omega_min_rad_s: 1.0, omega_max_rad_s: 1000.0}
"""


def _snakemake(work: Path, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "SOURCE_DATE_EPOCH": "0"}
    return subprocess.run([*SNAKEMAKE, *args, "--config", "release=paper"], cwd=work, env=env,
                          capture_output=True, text=True, timeout=900)


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    work = tmp_path_factory.mktemp("displays")
    for name in ("Snakefile", "workflow", "scripts", "config", "profiles", "examples"):
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, work / name, symlinks=True)
        else:
            shutil.copy(src, work / name)
    link = work / "workflow" / "schemas" / "scene.schema.yaml"
    if link.is_symlink():
        link.unlink()
        shutil.copy(ROOT / "src" / "hapfid" / "schemas" / "scene.schema.yaml", link)
    lab = tmp_path_factory.mktemp("lab")  # a scene file outside the tree
    (lab / "stable.yaml").write_text(STABLE)
    config = yaml.safe_load((work / "config" / "config.yaml").read_text())
    config["displays"].update(scenes=["examples/my_display.yaml", str(lab / "stable.yaml")],
                              n_points=200, models=["continuous"])
    config["displays"]["characterize"]["n_points"] = 300
    (work / "config" / "config.yaml").write_text(yaml.safe_dump(config))
    # a finished release of the paper beside it
    release = work / "results" / "paper"
    release.mkdir(parents=True)
    (release / "table1_optimal_mbk.csv").write_text("M,B,K\n0.1,1,50\n")
    digest = file_sha256(release / "table1_optimal_mbk.csv")
    (release / "MANIFEST").write_text(f"{digest}  table1_optimal_mbk.csv\n")
    # one capture of the stable display, as `hapfid capture` or a device would leave it
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = hapfid.load_scene(lab / "stable.yaml")
    captures = work / "data" / "captures" / "lab_stable"
    write_capture(hapfid.simulate(scene), captures / "dev0.parquet")
    return work


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def test_displays_run_outside_the_release_and_say_what_is_unstable(work):
    before = _snapshot(work / "results" / "paper")
    run = _snakemake(work, "displays", "--cores", "2")
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert _snapshot(work / "results" / "paper") == before  # byte-identical, still sealed
    mine = work / "results" / "displays" / "my_display"
    for name in ("theory.pdf", "theory.png", "characterization.csv", "characterization.json",
                 "margin.json", "margin.html"):
        assert (mine / name).stat().st_size > 100
    assert not (mine / "estimates").exists()  # no capture of it: nothing estimated
    lab = work / "results" / "displays" / "lab_stable"
    for name in ("measured_lab_stable.pdf", "sysid_lab_stable.csv",
                 "measured_vs_theory_lab_stable.csv", "estimates/lab_stable.parquet"):
        assert (lab / name).stat().st_size > 100
    # on the console of the run, not only in a log
    assert "my_display is UNSTABLE" in run.stderr
    assert "Re Z < 0" in run.stderr
    assert "lab_stable is UNSTABLE" not in run.stderr
    assert "UNSTABLE" in (mine / "margin.html").read_text()


def test_a_dropped_capture_reruns_exactly_its_estimate(work):
    first = _snakemake(work, "displays", "--cores", "2")
    assert first.returncode == 0, first.stderr[-3000:]
    folder = work / "data" / "captures" / "lab_stable"
    shutil.copy(folder / "dev0.parquet", folder / "dev1.parquet")
    dry = _snakemake(work, "displays", "-n")
    assert dry.returncode == 0, dry.stderr[-3000:]
    jobs = dry.stdout + dry.stderr
    assert "display_estimate" in jobs
    for other in ("display_theory", "display_margin", "display_characterize",
                  "capture_simulated", "theory_figure"):
        assert other not in jobs
