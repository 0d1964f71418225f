"""Parsing the Snakefile is cheap: no library module beyond a few light ones is imported, and
each parse-time shortcut agrees with the library function it stands in for."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import yaml
from conftest import ROOT

CONFIG = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
HEAVY = ["pandas", "scipy", "matplotlib", "cvxpy", "statsmodels", "pyarrow",
         "hapfid.simulation", "hapfid.perception", "hapfid.paper", "hapfid.capture.record"]

PARSE = """
import json, sys
from snakemake.cli import main
try:
    main(["--list-rules", "--quiet"])
except SystemExit:
    pass
import os
from hapfid.rulescript import JOB_ENVIRONMENT
sys.__stdout__.write("MODULES " + json.dumps(sorted(sys.modules)) + "\\n")
sys.__stdout__.write("ENV " + json.dumps({k: os.environ.get(k) for k in JOB_ENVIRONMENT}) + "\\n")
"""


def test_parsing_the_workflow_imports_nothing_heavy(tmp_path):
    for name in ("Snakefile", "workflow", "scripts", "config", "profiles"):
        src = ROOT / name
        (shutil.copytree if src.is_dir() else shutil.copy)(src, tmp_path / name)
    from hapfid.rulescript import JOB_ENVIRONMENT

    env = {k: v for k, v in os.environ.items() if k not in JOB_ENVIRONMENT}
    res = subprocess.run([sys.executable, "-c", PARSE], cwd=tmp_path, capture_output=True,
                         text=True, timeout=120, env=env)
    line = next(x for x in res.stdout.splitlines() if x.startswith("MODULES "))
    modules = set(json.loads(line.removeprefix("MODULES ")))
    assert "capture_all" in res.stdout, res.stderr[-3000:]
    loaded = sorted(h for h in HEAVY if h in modules)
    assert not loaded, f"parsing the Snakefile imported {loaded}"
    # the jobs a run starts inherit the malloc settings of decision 0143
    line = next(x for x in res.stdout.splitlines() if x.startswith("ENV "))
    assert json.loads(line.removeprefix("ENV ")) == JOB_ENVIRONMENT


def test_perception_panels_are_the_library_panels():
    from hapfid.paper.perception import PANEL_EXPERIMENT

    assert sorted(CONFIG["fig08"]["scenes"]) == sorted(PANEL_EXPERIMENT)


def test_trial_file_listing_matches_the_library(tmp_path):
    from hapfid.perception import find_trial_files

    for name in ("b.csv", "a.parquet", "c.txt", "d.CSV"):
        (tmp_path / name).write_text("")
    (tmp_path / "sub.csv").mkdir()
    smk = (ROOT / "workflow" / "rules" / "perception.smk").read_text()
    assert 'p.suffix in (".csv", ".parquet") and p.is_file()' in smk
    listed = sorted(str(p) for p in tmp_path.iterdir()
                    if p.suffix in (".csv", ".parquet") and p.is_file())
    assert listed == [str(p) for p in find_trial_files(tmp_path)]


def test_sweep_chunk_count_matches_the_library():
    import math

    from hapfid.sweep import n_chunks

    for spec in CONFIG["sweeps"].values():
        points = math.prod(len(v) for v in spec["grid"].values())
        assert math.ceil(points / spec["chunk_size"]) == n_chunks(spec["grid"], spec["chunk_size"])
    smk = (ROOT / "workflow" / "rules" / "common.smk").read_text()
    assert "math.ceil(points / int(spec[\"chunk_size\"]))" in smk


def test_every_rule_script_uses_the_shared_trailer():
    for script in sorted((ROOT / "scripts").glob("*.py")):
        text = script.read_text()
        assert "run(main, snakemake)" in text, script.name
        assert "sys.stderr = open(" not in text, script.name


def test_params_hash_the_same_without_pandas():
    # common.smk hashes params with Snakemake's builtin serializer unless pandas is imported;
    # for every value a config can give, that is the string the pandas-aware one gives.
    from snakemake.persistence import PersistenceBase

    class Serializers:
        _serialize_param_builtin = PersistenceBase._serialize_param_builtin

    self = Serializers()
    values = [CONFIG, CONFIG["estimate"]["frequency"], [1.0, 2.5], "{fig}", 3, None, True,
              {"a": [1, {"b": 2.0}]}]
    for value in values:
        assert PersistenceBase._serialize_param_builtin(self, value) == (
            PersistenceBase._serialize_param_pandas(self, value))
