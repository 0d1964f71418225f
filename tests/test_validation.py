"""The validation door: scenes refused with the file, the field and the fix, never silently."""

from __future__ import annotations

import copy
import os
import subprocess
import time

import pytest
import yaml
from conftest import ROOT

import hapfid
from hapfid.exceptions import ConfigError, SceneError
from hapfid.validation import MAX_MESSAGE, check_release_name, check_workflow_config, loads_yaml

FIG03 = (ROOT / "config" / "scenes" / "fig03_spring.yaml").read_text()


def _scene_file(tmp_path, text, name="s.yaml"):
    path = tmp_path / name
    path.write_text(text) if isinstance(text, str) else path.write_bytes(text)
    return path


def _refused(path, *needles):
    with pytest.raises(SceneError) as info:
        hapfid.load_scene(path)
    message = str(info.value)
    assert str(path) in message and len(message) <= MAX_MESSAGE
    for needle in needles:
        assert needle in message, message
    return message


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("mass_kg: 0.1", "mass_kg: .nan", "device.mass_kg"),
        ("damping_Ns_per_m: 0.1", "damping_Ns_per_m: .inf", "device.damping_Ns_per_m"),
        ("stiffness_N_per_m: 10.0", "stiffness_N_per_m: .inf", "environment.stiffness_N_per_m"),
        ("sample_period_s: 0.001", "sample_period_s: .inf", "render.sample_period_s"),
        ("sample_period_s: 0.001", "sample_period_s: .nan", "render.sample_period_s"),
        ("omega_max_rad_s: 1000.0", "omega_max_rad_s: .inf", "band.omega_max_rad_s"),
        ("delay: {delay_s: 0.0}", "delay: {delay_s: .nan}", "effects.delay.delay_s"),
        ("effects.delay.delay_s: 0.008", "effects.delay.delay_s: .nan",
         "variants.3.set.effects.delay.delay_s"),
    ],
)
def test_non_finite_numbers_are_refused_naming_the_field(tmp_path, old, new, field):
    assert old in FIG03
    _refused(_scene_file(tmp_path, FIG03.replace(old, new, 1)), field, "not a finite number")


def test_duplicate_key_is_refused(tmp_path):
    text = FIG03 + "environment: {type: spring, stiffness_N_per_m: 5000.0}\n"
    _refused(_scene_file(tmp_path, text), "duplicate key 'environment'", "line")


def test_sexagesimal_is_not_a_number(tmp_path):
    text = FIG03.replace("sample_period_s: 0.001", "sample_period_s: 1:00")
    _refused(_scene_file(tmp_path, text), "render.sample_period_s", "'1:00' is not of type")


def test_yaml_12_scalars():
    data = loads_yaml("a: 012\nb: 1e3\nc: yes\nd: 0x1f\ne: -.inf\nf: 1_000\ng: 2015-01-01\n",
                      "<t>", SceneError)
    assert data == {"a": 12, "b": 1000.0, "c": "yes", "d": 31, "e": float("-inf"),
                    "f": "1_000", "g": "2015-01-01"}


def test_alias_bomb_is_refused_fast(tmp_path):
    lines = ["a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    for i in range(1, 9):
        prev = chr(ord("a") + i - 1)
        cur = chr(ord("a") + i)
        lines.append(f"{cur}: &{cur} [{', '.join(['*' + prev] * 9)}]")
    path = _scene_file(tmp_path, "\n".join(lines) + "\n")
    start = time.monotonic()
    _refused(path, "alias")
    assert time.monotonic() - start < 5.0  # was 35 s and a MemoryError


def test_expanded_size_is_bounded(tmp_path):
    # Few aliases, each of a large list: under the alias limit, over the expanded size.
    big = "[" + ", ".join(["0"] * 5000) + "]"
    text = f"name: x\nbig: &b {big}\n" + "".join(f"k{i}: *b\n" for i in range(60))
    _refused(_scene_file(tmp_path, text), "more than")


def test_non_utf8_file_is_named(tmp_path):
    path = _scene_file(tmp_path, FIG03.encode().replace(b"Paper", b"Pap\xe9r"))
    _refused(path, "not UTF-8", "offset")


def test_float_grid_size_is_refused_with_the_fix(tmp_path):
    text = FIG03.replace("omega_max_rad_s: 1000.0}", "omega_max_rad_s: 1000.0, n_points: 2000.0}")
    _refused(_scene_file(tmp_path, text), "band.n_points", "whole number")


@pytest.mark.parametrize("name", [".", "..", "x" * 300, "-x", "a/b"])
def test_scene_names_that_are_not_file_names_are_refused(tmp_path, name):
    text = FIG03.replace("name: fig03_spring", f"name: '{name}'")
    _refused(_scene_file(tmp_path, text), "field name")


def test_schema_error_is_bounded_even_for_a_huge_value(tmp_path):
    huge = "[" + ", ".join(["1"] * 10_000) + "]"
    text = FIG03.replace("mass_kg: 0.1", f"mass_kg: {huge}")
    message = _refused(_scene_file(tmp_path, text), "device.mass_kg")
    assert len(message) < 600


def test_missing_scene_names_the_file_without_blaming_the_config(tmp_path):
    message = _refused(tmp_path / "nope.yaml", "not found")
    assert "config.yaml" not in message


# --- the workflow configuration ----------------------------------------------------------------
CONFIG = ROOT / "config" / "config.yaml"
SCHEMA = ROOT / "workflow" / "schemas" / "config.schema.yaml"


@pytest.fixture(scope="module")
def config():
    return yaml.safe_load(CONFIG.read_text())


def _config_refused(config, *needles, files=()):
    with pytest.raises(ConfigError) as info:
        cwd = os.getcwd()
        os.chdir(ROOT)  # scene paths in the config are relative to the workflow
        try:
            check_workflow_config(config, files, SCHEMA)
        finally:
            os.chdir(cwd)
    message = str(info.value)
    assert len(message) <= MAX_MESSAGE
    for needle in needles:
        assert needle in message, message
    return message


def test_the_repository_config_passes(config):
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        check_workflow_config(config, [CONFIG], SCHEMA)
    finally:
        os.chdir(cwd)


@pytest.mark.parametrize("release", ["../../escape", "0.1.0/sub", ".", "..", "a..b", "/abs", ""])
def test_release_names_outside_one_folder_are_refused(config, release):
    _config_refused({**config, "release": release}, "field release")
    with pytest.raises(ConfigError):
        check_release_name(release)


def test_an_unknown_key_is_named_not_the_schema_dumped(config):
    message = _config_refused({**config, "bogus": 1}, "unknown key(s) 'bogus'")
    assert len(message) < 600


def test_sweep_grid_values_are_checked_at_parse_time(config):
    for grid, needle in (({"effects.delay.delay_ms": [5.0]}, "delay_ms"),
                         ({"effects.delay.delay_s": [0.0055]}, "5.5 samples")):
        bad = copy.deepcopy(config)
        bad["sweeps"]["spring_damper_delay_grid"]["grid"] = grid
        _config_refused(bad, "sweeps.spring_damper_delay_grid", needle)


def test_reversed_bands_are_refused(config):
    bad = copy.deepcopy(config)
    bad["table1"]["band_rad_s"] = [1000.0, 0.1]
    _config_refused(bad, "table1.band_rad_s", "must increase")


def test_config_file_duplicates_and_sexagesimal_are_refused(config, tmp_path):
    text = CONFIG.read_text()
    dup = tmp_path / "dup.yaml"
    dup.write_text(text + "\nrelease: null\n")
    _config_refused(config, "duplicate key 'release'", str(dup), files=[dup])
    sexa = tmp_path / "sexa.yaml"
    sexa.write_text(text.replace("chunk_size: 24", "chunk_size: 1:00"))
    _config_refused(config, "chunk_size", "'1:00'", files=[sexa])


def test_an_overlay_config_file_needs_only_what_it_changes(config, tmp_path):
    # `snakemake --configfile overlay.yaml` layers a partial file over config/config.yaml
    overlay = tmp_path / "overlay.yaml"
    overlay.write_text("release: small\natlas:\n  n_points: 100\n")
    merged = {**config, "release": "small", "atlas": {"n_points": 100}}
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        check_workflow_config(merged, [CONFIG, overlay], SCHEMA)
    finally:
        os.chdir(cwd)
    # ...but what it says is still checked, naming the overlay
    overlay.write_text("atlas:\n  n_pionts: 100\n")
    _config_refused(config, "n_pionts", str(overlay), files=[CONFIG, overlay])


def test_config_nan_is_refused(config):
    bad = copy.deepcopy(config)
    bad["table1"]["band_rad_s"] = [0.1, float("nan")]
    _config_refused(bad, "table1.band_rad_s.1", "not a finite number")


# --- releases -------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["build", "displays", "benchmarks"])
def test_folders_of_the_workflow_are_not_release_names(name):
    # results/build/ is the open build tree a release is sealed from (decision 0023)
    from hapfid.exceptions import ConfigError
    from hapfid.validation import check_release_name

    with pytest.raises(ConfigError, match=f"field release: '{name}' is reserved"):
        check_release_name(name)


def test_cli_simulated_captures_are_git_ignored():
    probe = "data/captures/some_scene/clisim0.parquet"
    run = subprocess.run(["git", "check-ignore", "-q", probe], cwd=ROOT)
    assert run.returncode == 0


def test_a_bad_variant_value_is_refused_at_load(tmp_path):
    text = FIG03.replace("effects.delay.delay_s: 0.005}", "effects.delay.delay_s: soon}")
    _refused(_scene_file(tmp_path, text), "variants.2", "effects.delay.delay_s")
