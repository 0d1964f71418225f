"""A capture dropped into data/captures/{scene}/ re-runs exactly the estimates that read it.

Dry runs on the session's shared workflow run (tests/conftest.py): the capture is dropped in,
the plan is read, and the capture is taken out again, so the tree is as it was.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest
from conftest import run_snakemake

pytestmark = pytest.mark.slow
TARGET = ["estimate_all", "--config", "release=e2e"]


def _plan(tree: Path, *config: str) -> dict[str, int]:
    res = run_snakemake(tree, *TARGET, *config, "-n")
    assert res.returncode == 0, res.stderr[-3000:]
    text = res.stdout + res.stderr
    if "Nothing to be done" in text:
        return {}
    table = text.split("Job stats:")[1].split("total")[0]
    return {m[1]: int(m[2]) for m in re.finditer(r"^(\w+)\s+(\d+)$", table, re.M)}


def _dropped_plan(tree: Path, scene: str) -> dict[str, int]:
    folder = tree / "data" / "captures" / scene
    device = folder / "device0.parquet"
    shutil.copy(folder / "sim0.parquet", device)
    try:
        return _plan(tree)
    finally:
        device.unlink()


def test_the_shared_run_is_up_to_date(workflow_tree):
    assert _plan(workflow_tree) == {}


def test_dropped_capture_reruns_only_its_dependents(workflow_tree):
    assert _dropped_plan(workflow_tree, "fig07_spring_damper_delay-td05ms") == {
        "estimate_condition": 1,  # td05ms only
        "fig07_figure": 1,  # fig07b (fig07a draws td00ms only)
        "fig07_recoveries": 1,
        "estimate_all": 1,
    }
    assert _plan(workflow_tree) == {}  # taken out again: nothing to do


def test_dropped_open_loop_run_reruns_only_the_open_loop_table(workflow_tree):
    assert _dropped_plan(workflow_tree, "phantom_open_loop") == {
        "sysid_open_loop": 1, "estimate_all": 1}


def test_dropped_fig08_capture_reruns_only_its_panel(workflow_tree):
    plan = _dropped_plan(workflow_tree, "fig08b_delay_damping-td14ms")
    assert plan == {"sysid_fig08_layer": 1, "estimate_all": 1}


def test_an_emulated_run_is_pooled_only_when_asked(workflow_tree, tmp_path):
    folder = workflow_tree / "data" / "captures" / "phantom_open_loop"
    emulated = folder / "emu0.parquet"
    shutil.copy(folder / "sim0.parquet", emulated)
    pool = tmp_path / "pool.yaml"  # (--config would pass the nested flag as a string)
    pool.write_text("capture:\n  pool_emulated: true\n")
    try:
        assert _plan(workflow_tree) == {}  # an emulated run is not a device run
        assert _plan(workflow_tree, "--configfile", str(pool)) == {
            "sysid_open_loop": 1, "estimate_all": 1}
    finally:
        emulated.unlink()
