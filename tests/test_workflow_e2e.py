"""The real workflow, end to end, on the small test config (the shared run of conftest.py)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml
from conftest import SNAKEMAKE as SNAKEMAKE_BIN

from hapfid.provenance import file_sha256

SNAKEMAKE = [str(SNAKEMAKE_BIN)]
REQUIRED_SIDECAR_KEYS = {"rule", "inputs", "params", "code", "packages", "created", "outputs"}
pytestmark = pytest.mark.slow


@pytest.fixture
def workdir(workflow_tree) -> Path:
    """The session's shared workflow run (tests/conftest.py)."""
    return workflow_tree


def _with_theory_points(config_text: str, n_points: int) -> str:
    """The config with theory.n_points changed (a text replace would hit other sections)."""
    config = yaml.safe_load(config_text)
    assert config["theory"]["n_points"] == 200
    config["theory"]["n_points"] = n_points
    return yaml.safe_dump(config)


def results(workdir: Path) -> Path:
    """The sealed release of the shared run."""
    return workdir / "results" / "e2e"


def build(workdir: Path) -> Path:
    """The build tree the release was sealed from (decision 0023)."""
    return workdir / "results" / "build"


def _snakemake(workdir: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*SNAKEMAKE, "--cores", "2", *args], cwd=workdir,
                          capture_output=True, text=True, timeout=600)


def _why(run: subprocess.CompletedProcess, workdir: Path) -> str:
    """A failed run's refusals and the logs of its failed jobs (its own output is long)."""
    import re

    text = run.stdout + run.stderr
    lines = [line for line in text.splitlines() if line.startswith(("hapfid", "Error in rule"))]
    for log in re.findall(r"log: (\S+) \(check log", text):
        path = workdir / log
        lines.append(f"--- {log}:\n" + (path.read_text()[-2000:] if path.exists() else "-"))
    return "\n".join(lines) or text[-3000:]


def _same_code_as_the_release(workdir: Path) -> bool:
    """Whether the library's commit is the one the release recorded (figures embed it)."""
    from hapfid.provenance import code_version

    recorded = json.loads((results(workdir) / "fig03_spring.prov.json").read_text())["code"]
    return recorded == code_version()


def _rules_run(run: subprocess.CompletedProcess) -> list[str]:
    """The rules of the jobs a run finished (Snakemake's 'Finished jobid: N (Rule: x)')."""
    import re

    return re.findall(r"Finished jobid: \d+ \(Rule: (\w+)\)", run.stdout + run.stderr)


def test_every_theory_figure_and_sidecar(workdir):
    config = yaml.safe_load((workdir / "config" / "config.yaml").read_text())
    names = [*config["theory"]["figures"], "fig02_effective_impedance_chart"]
    for name in names:
        for ext in ("pdf", "png"):
            assert (results(workdir) / f"{name}.{ext}").stat().st_size > 1000
        sidecar = json.loads((results(workdir) / f"{name}.prov.json").read_text())
        assert REQUIRED_SIDECAR_KEYS <= set(sidecar)
        assert {"numpy", "scipy", "matplotlib", "cvxpy", "hapfid"} <= set(sidecar["packages"])
        assert {"git_commit", "git_dirty", "package_version"} <= set(sidecar["code"])
        for out in sidecar["outputs"]:  # listed by name, beside the sidecar
            assert file_sha256(results(workdir) / out["path"]) == out["sha256"]
    fig03 = json.loads((results(workdir) / "fig03_spring.prov.json").read_text())
    scene = fig03["inputs"]["scene"][0]
    assert file_sha256(workdir / scene["path"]) == scene["sha256"]
    assert fig03["params"]["n_points"] == 200


def test_every_sidecar_lists_files_that_exist(workdir):
    sidecars = sorted(results(workdir).rglob("*.prov.json"))
    assert sidecars
    for path in sidecars:
        record = json.loads(path.read_text())
        assert REQUIRED_SIDECAR_KEYS <= set(record), path


def test_every_output_of_the_release_audits_ok(workdir, monkeypatch):
    # in place, against the current config: no STALE cried on a build nothing changed since
    from hapfid.audit import audit, format_audit
    from hapfid.release import read_manifest, verify_release

    monkeypatch.chdir(workdir)
    config = yaml.safe_load((workdir / "config" / "config.yaml").read_text())
    assert verify_release(results(workdir)).intact
    outputs = [k for k in read_manifest(results(workdir)) if not k.endswith(".prov.json")]
    assert len(outputs) > 50
    for rel in outputs:
        node = audit(results(workdir) / rel, root=workdir, config=config)
        assert not node.problems, format_audit(node)


def test_second_run_does_no_work(workdir):
    dry = subprocess.run([*SNAKEMAKE, "-n", "--cores", "2"], cwd=workdir, capture_output=True,
                         text=True, timeout=300)
    assert dry.returncode == 0, dry.stderr[-2000:]
    assert "Nothing to be done" in dry.stdout + dry.stderr


def test_figures_are_byte_reproducible(workdir):
    target = build(workdir) / "fig05a_spring_damper_cutoff.png"
    files = (target, target.with_suffix(".pdf"))
    sidecar = target.with_suffix("").with_suffix(".prov.json")

    def code() -> dict:
        return json.loads(sidecar.read_text())["code"]

    def rebuild() -> dict:
        # in the build tree: the sealed release is not touched
        before = [p.stat().st_mtime_ns for p in files]
        run = subprocess.run([*SNAKEMAKE, str(target.relative_to(workdir)), "--cores", "1",
                              "--forcerun", "theory_figure"],
                             cwd=workdir, capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stderr[-2000:]
        # written again, not kept
        assert all(p.stat().st_mtime_ns != t for p, t in zip(files, before, strict=True))
        return {p: file_sha256(p) for p in files}

    # The shared run's files (2 cores, beside other jobs) against a rebuild on 1 core. The
    # figures embed the library's git commit: if someone committed since the shared run, two
    # rebuilds back to back are compared instead.
    built, commit = {p: file_sha256(p) for p in files}, code()
    rebuilt = rebuild()
    if code() != commit:
        built, rebuilt = rebuilt, rebuild()
    assert rebuilt == built
    sealed = results(workdir) / target.name
    assert file_sha256(sealed) == rebuilt[target]  # the release holds the same bytes


def test_sweep_ran_as_one_job_per_chunk(workdir):
    import pandas as pd

    sweep = results(workdir) / "sweeps"
    chunks = sorted((sweep / "spring_damper_delay_grid").glob("chunk*.parquet"))
    assert [c.name for c in chunks] == ["chunk0.parquet", "chunk1.parquet"]
    table = pd.read_parquet(sweep / "spring_damper_delay_grid.parquet")
    assert len(table) == 4 and set(table["status"]) == {"optimal"}
    assert (sweep / "spring_damper_delay_grid_summary.png").stat().st_size > 1000


def test_a_sealed_release_is_never_rewritten_and_an_identical_build_is_a_no_op(workdir):
    manifest = results(workdir) / "MANIFEST"
    sealed = manifest.read_bytes()
    config = workdir / "config" / "config.yaml"
    original = config.read_text()
    try:
        config.write_text(_with_theory_points(original, 201))
        run = _snakemake(workdir)
        assert run.returncode != 0
        assert "is a sealed release and this build differs" in run.stdout + run.stderr
        assert "release:" in run.stderr  # the fix: a new release name
    finally:
        config.write_text(original)
    assert manifest.read_bytes() == sealed
    # the build made again as it was: sealing it into the same release writes nothing (when
    # nobody committed since the shared run: the figures embed the library's commit)
    again = _snakemake(workdir)
    if _same_code_as_the_release(workdir):
        assert again.returncode == 0, _why(again, workdir)
        assert "already sealed with these files" in again.stderr
    assert manifest.read_bytes() == sealed


def test_a_new_capture_makes_a_new_release_from_the_jobs_it_touches(workdir):
    # One capture dropped in, one new release name: only the jobs the capture touches run
    # (at most 5 and the seal), the earlier release stays byte for byte, both audit clean.
    from hapfid.release import diff_releases, verify_release

    before = {p: p.read_bytes() for p in sorted(results(workdir).rglob("*")) if p.is_file()}
    folder = next((workdir / "data" / "captures").glob("fig07_*-td05ms"))
    new = folder / "dev0.parquet"
    shutil.copy(folder / "sim0.parquet", new)
    try:
        run = _snakemake(workdir, "--config", "release=e2e-next")
        assert run.returncode == 0, _why(run, workdir)
        rules = [r for r in _rules_run(run) if r != "all"]
        assert 1 < len(rules) <= 6 and rules[-1] == "release", rules
        after = {p: p.read_bytes() for p in sorted(results(workdir).rglob("*")) if p.is_file()}
        assert after == before
        nxt = workdir / "results" / "e2e-next"
        assert verify_release(results(workdir)).intact and verify_release(nxt).intact
        diff = diff_releases(results(workdir), nxt)
        assert diff.changed and not diff.tampered and not diff.removed, diff.format()
        for name in diff.changed[:3]:
            audited = subprocess.run([str(SNAKEMAKE_BIN.with_name("hapfid")), "audit",
                                      f"results/e2e-next/{name}"], cwd=workdir,
                                     capture_output=True, text=True, timeout=120)
            assert audited.returncode == 0, audited.stdout[-2000:]
    finally:  # the tree as it was: the capture gone, the build remade, the extra release
        new.unlink()
        shutil.rmtree(workdir / "results" / "e2e-next", ignore_errors=True)
        (workdir / "results" / ".receipts" / "e2e-next.json").unlink(missing_ok=True)
        restore = _snakemake(workdir)
        assert restore.returncode == 0 or not _same_code_as_the_release(workdir), _why(
            restore, workdir)


def test_report_builds_self_contained(report):
    html = report.read_text(errors="replace")
    assert report.stat().st_size > 100_000
    for name in ("fig03_spring", "fig01b_block_diagram", "spring_damper_delay_grid_summary"):
        assert name in html
    assert "Rendered dynamics (sections 2-4)" in html


def test_audit_names_a_changed_scene_and_a_changed_parameter(workdir):
    from hapfid.cli import main

    fig = "results/e2e/fig03_spring.pdf"
    cwd = os.getcwd()
    os.chdir(workdir)
    try:
        assert main(["audit", fig]) == 0
        config = workdir / "config" / "config.yaml"
        scene = workdir / "config" / "scenes" / "fig03_spring.yaml"
        original_config, original_scene = config.read_text(), scene.read_text()
        try:
            scene.write_text(original_scene + "\n# edited\n")
            config.write_text(_with_theory_points(original_config, 300))
            from hapfid.audit import audit, format_audit

            text = format_audit(audit(fig, config=yaml.safe_load(config.read_text())))
            assert "config/scenes/fig03_spring.yaml changed" in text
            assert "parameter theory.n_points" in text and "recorded 200, now 300" in text
            assert main(["audit", fig]) == 1
        finally:
            config.write_text(original_config)
            scene.write_text(original_scene)
    finally:
        os.chdir(cwd)
