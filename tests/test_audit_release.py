"""Audit chains and releases, on real files: sidecars, parquet metadata, MANIFESTs."""

from __future__ import annotations

import json

import matplotlib.pyplot as plt
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from hapfid.audit import audit, format_audit
from hapfid.plots import save_figure
from hapfid.provenance import PARQUET_KEY, provenance_record
from hapfid.tables import write_table


@pytest.fixture
def chain(tmp_path, monkeypatch):
    """scene.yaml + capture.parquet -> estimate.parquet -> table + figure, with provenance."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "scene.yaml").write_text("name: s\n")
    capture = pa.table({"x": [1.0, 2.0]}).replace_schema_metadata(
        {PARQUET_KEY: json.dumps({"rule": "capture", "inputs": {},
                                  "source": {"kind": "simulator", "seed": 3}})})
    pq.write_table(capture, "capture.parquet")
    est_record = provenance_record(rule="estimate", inputs={"capture": "capture.parquet",
                                                            "scene": "scene.yaml"},
                                   params={"window": 200})
    est = pa.table({"z": [0.5]}).replace_schema_metadata({PARQUET_KEY: json.dumps(est_record)})
    pq.write_table(est, "estimate.parquet")
    record = provenance_record(rule="table", inputs={"estimate": "estimate.parquet"},
                               params={"digits": 3})
    write_table(pd.DataFrame({"K": [50.123]}), "rel/table9_demo", record)
    fig, _ = plt.subplots()
    save_figure(fig, "rel/fig99_demo", record)
    return tmp_path


def test_clean_chain_reaches_the_raw_inputs(chain):
    node = audit("rel/table9_demo.csv")
    assert not node.problems and not node.stale
    [est] = node.children
    assert est.record["rule"] == "estimate"
    assert {c.path for c in est.children} == {"capture.parquet", "scene.yaml"}
    capture = next(c for c in est.children if c.path == "capture.parquet")
    assert capture.record["source"]["kind"] == "simulator"
    text = format_audit(node)
    assert "OK:" in text and "scene.yaml" in text and "source=kind=simulator" in text


@pytest.mark.parametrize("victim", ["scene.yaml", "capture.parquet"])
def test_a_changed_input_is_named_and_everything_above_is_stale(chain, victim):
    with open(victim, "ab") as fh:
        fh.write(b"\n# edited\n")
    node = audit("rel/fig99_demo.pdf")
    assert [p.path for p in node.problems] == [victim]
    assert node.stale and node.children[0].stale
    assert f"{victim} changed" in format_audit(node)
    assert json.loads(json.dumps(node.to_dict()))["stale"] is True


def test_a_missing_input_and_a_non_output(chain):
    (chain / "scene.yaml").unlink()
    assert "scene.yaml is missing" in format_audit(audit("rel/table9_demo.md"))
    with pytest.raises(ValueError, match="no provenance record"):
        audit(_plain_file(chain))
    with pytest.raises(FileNotFoundError):
        audit("rel/nope.pdf")


def _plain_file(root):
    path = root / "plain.txt"
    path.write_text("x")
    return path


def test_figures_embed_their_provenance_without_the_creation_time(chain):
    from PIL import Image

    embedded = json.loads(Image.open(chain / "rel" / "fig99_demo.png").text[PARQUET_KEY])
    assert embedded["rule"] == "table" and "created" not in embedded
    assert embedded["inputs"]["estimate"][0]["path"] == "estimate.parquet"
    assert PARQUET_KEY.encode() in (chain / "rel" / "fig99_demo.pdf").read_bytes()


def test_a_parquet_output_is_the_same_bytes_whenever_it_is_written(tmp_path, monkeypatch):
    # its embedded record leaves out the creation time, as a figure's does
    from hapfid.provenance import read_parquet_provenance, write_parquet

    table = pd.DataFrame({"z": [0.5, 1.5]})
    digests = []
    for epoch in ("1000", "2000"):
        monkeypatch.setenv("SOURCE_DATE_EPOCH", epoch)
        path = write_parquet(table, tmp_path / f"t{epoch}.parquet",
                             provenance_record(rule="estimate", params={"w": 1}))
        digests.append(path.read_bytes())
        assert "created" not in read_parquet_provenance(path)
    assert digests[0] == digests[1]
