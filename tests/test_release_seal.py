"""Releases sealed from the build tree, and a tamper suite: which tool catches which edit.

A small build tree (``results/build``) is made from real files: a capture and a scene (root
inputs), an estimate parquet, a table and a figure with sidecars, and an exploratory file
that is no target. It is sealed as ``results/r1`` (decision 0023), then edited the ways
docs/provenance.md lists; each edit must be caught by the tools that table names, with exit
status 1 and the file named.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from hapfid.audit import audit, format_audit
from hapfid.cli import main
from hapfid.exceptions import ReleaseError
from hapfid.plots import save_figure
from hapfid.provenance import IN_TREE, PARQUET_KEY, provenance_record
from hapfid.release import (
    BUILD_DIR,
    MANIFEST,
    diff_releases,
    read_manifest,
    reseal_release,
    seal_release,
    verify_release,
)
from hapfid.tables import write_table

BUILD = Path(BUILD_DIR)
TARGETS = [BUILD / f"table9_demo.{e}" for e in ("csv", "md", "tex")] + [
    BUILD / f"fig99_demo.{e}" for e in ("pdf", "png")]


def _build(root: Path, K: float = 50.123) -> None:
    """scene.yaml + capture.parquet -> build/estimate.parquet -> table and figure."""
    (root / "scene.yaml").write_text("name: s\n")
    capture = pa.table({"x": [1.0, 2.0]}).replace_schema_metadata(
        {PARQUET_KEY: json.dumps({"rule": "capture", "inputs": {}})})
    pq.write_table(capture, root / "capture.parquet")
    (root / BUILD).mkdir(parents=True, exist_ok=True)
    est_record = provenance_record(rule="estimate", inputs={"capture": "capture.parquet",
                                                            "scene": "scene.yaml"},
                                   params={"window": 200}, tree=BUILD)
    est = pa.table({"z": [K / 100]}).replace_schema_metadata(
        {PARQUET_KEY: json.dumps(est_record)})
    pq.write_table(est, BUILD / "estimate.parquet")
    record = provenance_record(rule="table", inputs={"estimate": BUILD / "estimate.parquet"},
                               params={"digits": 3}, tree=BUILD)
    write_table(pd.DataFrame({"K": [K]}), BUILD / "table9_demo", record)
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, K])
    save_figure(fig, BUILD / "fig99_demo", record)
    plt.close(fig)
    (BUILD / "explore.csv").write_text("x\n1\n")  # no target: never sealed


@pytest.fixture
def sealed(tmp_path, monkeypatch) -> Path:
    monkeypatch.chdir(tmp_path)
    _build(tmp_path)
    seal_release(BUILD, "results/r1", TARGETS)
    shutil.copytree("results/r1", "results/pristine")
    return tmp_path


def test_a_release_holds_its_targets_and_what_they_were_made_from(sealed):
    listed = read_manifest("results/r1")
    assert set(listed) == {"estimate.parquet", "table9_demo.csv", "table9_demo.md",
                           "table9_demo.tex", "table9_demo.prov.json", "fig99_demo.pdf",
                           "fig99_demo.png", "fig99_demo.prov.json"}
    # inputs inside the tree are recorded relative to it, so the copies' records hold here
    record = json.loads(Path("results/r1/table9_demo.prov.json").read_text())
    assert record["inputs"]["estimate"] == [{"path": "estimate.parquet", IN_TREE: True,
                                             "sha256": listed["estimate.parquet"]}]
    node = audit("results/r1/table9_demo.csv")
    assert not node.problems, format_audit(node)
    assert node.children[0].path == "estimate.parquet" and not node.children[0].stale
    assert verify_release("results/r1").intact
    # the same build again: nothing written; the build changes later: the release does not
    before = Path("results/r1/MANIFEST").stat().st_mtime_ns
    assert not seal_release(BUILD, "results/r1", TARGETS).written
    # rebuilt with the same content: only the sidecars' creation time is new, no change either
    sidecar = BUILD / "table9_demo.prov.json"
    record = json.loads(sidecar.read_text())
    sidecar.write_text(json.dumps(record | {"created": "2099-01-01T00:00:00+00:00"}))
    assert not seal_release(BUILD, "results/r1", TARGETS).written
    sidecar.write_text(json.dumps(record | {"params": {"digits": 4}}))  # but a real change is
    with pytest.raises(ReleaseError, match="changed: table9_demo.prov.json"):
        seal_release(BUILD, "results/r1", TARGETS)
    assert Path("results/r1/MANIFEST").stat().st_mtime_ns == before


def test_a_targets_twins_come_with_it(sealed):
    # the figure's PNG and the table's other formats: listed by the sidecar of the target
    seal_release(BUILD, "results/twins", [BUILD / "table9_demo.csv", BUILD / "fig99_demo.pdf"])
    assert set(read_manifest("results/twins")) == set(read_manifest("results/r1"))


def test_a_sealed_release_is_never_overwritten_by_a_changed_build(sealed):
    _build(sealed, K=60.0)
    with pytest.raises(ReleaseError, match=r"(?s)sealed release.*changed: table9_demo.csv"
                                           r".*release:"):
        seal_release(BUILD, "results/r1", TARGETS)
    assert diff_releases("results/pristine", "results/r1").identical
    new = seal_release(BUILD, "results/r2", TARGETS)  # a new name seals the changed build
    assert new.written and verify_release("results/r2").intact
    diff = diff_releases("results/r1", "results/r2")
    assert "table9_demo.csv" in diff.changed and not diff.tampered
    forced = seal_release(BUILD, "results/r1", TARGETS, force=True)
    assert "changed: table9_demo.csv" in forced.changes


def test_a_build_file_that_differs_from_its_provenance_is_never_sealed(sealed):
    with open(BUILD / "estimate.parquet", "ab") as fh:  # its user recorded another hash
        fh.write(b"x")
    with pytest.raises(ReleaseError, match="estimate.parquet: differs from the hash"):
        seal_release(BUILD, "results/r3", TARGETS, force=True)
    assert not Path("results/r3").exists()


def _edit_table(root):
    path = Path("results/r1/table9_demo.csv")
    path.write_text(path.read_text().replace("50.123", "51.123"))


def _edit_figure(root):
    with open("results/r1/fig99_demo.png", "ab") as fh:
        fh.write(b"\0")


def _delete_sidecar(root):
    Path("results/r1/fig99_demo.prov.json").unlink()


def _edit_sidecar(root):
    path = Path("results/r1/table9_demo.prov.json")
    record = json.loads(path.read_text())
    record["params"]["digits"] = 4
    path.write_text(json.dumps(record))


def _manifest_lines(edit):
    path = Path("results/r1") / MANIFEST
    path.write_text("".join(f"{line}\n" for line in edit(path.read_text().splitlines())))


def _zero_a_hash(root):
    _manifest_lines(lambda lines: [("0" * 64 + line[64:]) if "table9_demo.csv" in line
                                   else line for line in lines])


def _add_a_line(root):
    _manifest_lines(lambda lines: [*lines, f"{'1' * 64}  table9_ghost.csv"])


def _delete_a_line(root):
    _manifest_lines(lambda lines: [line for line in lines if "table9_demo.csv" not in line])


def _swap_in_from_another_release(root):
    other = root / "other"
    other.mkdir()
    (other / BUILD).parent.mkdir(parents=True)
    prev = Path.cwd()
    import os

    os.chdir(other)
    try:
        _build(other, K=70.0)
        seal_release(BUILD, "results/r9", TARGETS)
    finally:
        os.chdir(prev)
    shutil.copy(other / "results/r9/table9_demo.csv", "results/r1/table9_demo.csv")


# case -> (edit, the file named, the output audited or None when audit cannot see the case)
TAMPER = {
    "edited table": (_edit_table, "table9_demo.csv", "table9_demo.csv"),
    "edited figure": (_edit_figure, "fig99_demo.png", "fig99_demo.png"),
    "deleted sidecar": (_delete_sidecar, "fig99_demo.prov.json", "fig99_demo.pdf"),
    "edited sidecar": (_edit_sidecar, "table9_demo.prov.json", "table9_demo.csv"),
    "MANIFEST hash zeroed": (_zero_a_hash, "table9_demo.csv", "table9_demo.csv"),
    "MANIFEST line added": (_add_a_line, "table9_ghost.csv", None),
    "MANIFEST line deleted": (_delete_a_line, "table9_demo.csv", "table9_demo.csv"),
    "file swapped between releases": (_swap_in_from_another_release, "table9_demo.csv",
                                      "table9_demo.csv"),
}


@pytest.mark.parametrize("case", list(TAMPER))
def test_every_tampering_is_caught_and_named(sealed, case, capsys):
    edit, named, audited = TAMPER[case]
    edit(sealed)
    if audited is not None:
        assert main(["audit", f"results/r1/{audited}", "--config", ""]) == 1
        out = capsys.readouterr()
        assert "TAMPERED" in out.out + out.err and named in out.out + out.err
    assert main(["diff", "results/pristine", "results/r1"]) == 1
    out = capsys.readouterr().out
    assert "TAMPERED" in out and named in out and "identical" not in out
    assert main(["release", "results/r1"]) == 1
    assert named in capsys.readouterr().err


def test_the_pristine_release_audits_and_diffs_clean(sealed, capsys):
    for name in ("table9_demo.csv", "fig99_demo.pdf", "estimate.parquet"):
        assert main(["audit", f"results/r1/{name}", "--config", ""]) == 0
    assert main(["diff", "results/pristine", "results/r1"]) == 0
    assert main(["release", "results/r1"]) == 0
    assert "sealed and intact" in capsys.readouterr().out


def test_release_refuses_a_folder_that_is_not_a_workflow_release(sealed, capsys):
    Path("plain").mkdir()
    (Path("plain") / "notes.txt").write_text("x")
    assert main(["release", "plain"]) == 2
    assert not (Path("plain") / MANIFEST).exists()
    assert "not a workflow release" in capsys.readouterr().err
    # re-sealing on purpose lists what it changes
    _delete_a_line(sealed)
    assert main(["release", "results/r1", "--force"]) == 0
    assert "re-sealed, added: table9_demo.csv" in capsys.readouterr().out
    assert verify_release("results/r1").intact
    # never over a file that differs from its sidecar, even forced
    _edit_table(sealed)
    assert main(["release", "results/r1", "--force"]) == 1
    assert "differs from its sidecar" in capsys.readouterr().err
    with pytest.raises(ReleaseError):
        reseal_release("results/r1", force=True)


@pytest.mark.parametrize(("recorded", "current", "changed"), [
    ({"segment_s": None, "window": 2}, {"window": 2}, False),  # a null the workflow drops
    ({"window": 2}, {"window": 2, "segment_s": None}, False),
    ({"segment_s": None}, {"segment_s": 4.0}, True),
    ({"window": 2}, {"window": 3}, True),
])
def test_recorded_parameters_are_compared_canonically(sealed, recorded, current, changed):
    from hapfid.audit import _param_changes

    record = {"config": {"estimate": recorded}}
    assert bool(_param_changes(record, {"estimate": current})) is changed
