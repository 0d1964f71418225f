"""The perception rules in the real workflow: trial files in data/perception/ replace the
synthetic participants, and a bad file stops the run with a message naming file, row, field."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pandas as pd
import pytest
import yaml
from conftest import ROOT, copy_workflow, run_snakemake
from perception_support import model, theory

from hapfid.paper.fig08_layers import read_layer, write_layer
from hapfid.perception import TRIAL_FIELDS, read_trials, synthesize_trials

pytestmark = pytest.mark.slow

TARGETS = ["results/build/table2_perception_statistics.csv",
           "results/build/table2_perception_participant_aware.csv",
           *(f"results/build/fig08/fig08{p}_perceived.parquet" for p in "abc")]


def snakemake(work: Path, *args: str) -> subprocess.CompletedProcess:
    # targets before --config: its values are nargs="*" and would swallow them
    return run_snakemake(work, *TARGETS, "--cores", "1", *args)


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    """A copy of the tree of its own (the tests' small config), built in ``results/build``.

    Its own, not the shared run's: it needs none of that run's outputs, so it runs on any
    worker while the shared run is being built, and leaves nothing behind for the others.
    """
    overrides = yaml.safe_load((ROOT / "tests" / "data" / "e2e_overrides.yaml").read_text())
    work = copy_workflow(tmp_path_factory.mktemp("perception"), overrides)
    # Stand-in theory layers, written after the scenes so the theory rule has nothing to redo:
    # the perception rules are what this test runs.
    for panel, rows in theory().groupby("panel"):
        write_layer(rows, work / f"results/build/fig08/fig08{panel}_theory.parquet",
                    {"rule": "test"})
    return work


def test_trial_files_replace_synthetic_participants(work):
    # (The synthetic path runs in tests/test_workflow_e2e.py, with an empty data/perception/.)
    lab = synthesize_trials(theory(), model(seed=99))[list(TRIAL_FIELDS)]
    lab["participant"] = lab["participant"].str.replace("S", "lab-")
    lab.to_csv(work / "data/perception/lab.csv", index=False)
    run = snakemake(work)
    assert run.returncode == 0, run.stderr[-3000:]
    trials, record = read_trials(work / "results/build/perception/trials.parquet")
    assert record["trials_source"] == "files"
    assert set(trials["source"]) == {"data/perception/lab.csv"}
    layer = read_layer(work / "results/build/fig08/fig08b_perceived.parquet")
    assert layer.attrs["provenance"]["trials_source"] == "files"
    assert (layer["n"] == 16).all()
    table = pd.read_csv(work / "results/build/table2_perception_statistics.csv")
    assert len(table) == 4
    aware = pd.read_csv(work / "results/build/table2_perception_participant_aware.csv")
    assert len(aware) == 8 and (aware["participants"] == 16).all()
    # same estimates as Table 2, which the paper-style table keeps
    assert aware.loc[3, "estimate"] == pytest.approx(table.loc[1, "estimate 2"], rel=1e-9)

    bad = lab.copy()
    bad.loc[10, "start_extreme"] = "middle"
    bad.to_csv(work / "data/perception/lab.csv", index=False)
    run = snakemake(work)  # the changed file re-runs the trial rule, which refuses it
    assert run.returncode != 0
    log = (work / "results/build/logs/perception_trials.log").read_text()
    assert "data/perception/lab.csv: row 11 (line 12): field 'start_extreme'" in log
