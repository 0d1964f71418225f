"""Hostile arguments, files and budgets: one line naming the argument or file, exit 2 (issue 29).

The cases are the benchmark's (``benchmarks/hostile_cli.py``, which also measures the time
and memory of each refusal in its own process); here they run in-process through
``hapfid.cli.main``. Beside them, the category: no number-valued option of any command escapes
the shared argument types, and those types refuse any text they do not accept.
"""

from __future__ import annotations

import argparse
import json
import math
import os

import pytest
import yaml
from conftest import ROOT
from hypothesis import given
from hypothesis import strategies as st

from benchmarks.hostile_cli import Case, cases
from hapfid.budget import (
    Budget,
    BudgetError,
    atlas_estimate,
    loop_roots_estimate,
    parse_duration,
    parse_size,
    simulation_estimate,
)
from hapfid.cli import build_parser, main
from hapfid.cli._types import integer, number
from hapfid.exceptions import CaptureError, ConfigError
from hapfid.scene import Scene, load_scene
from hapfid.validation import check_workflow_config, config_file_door


@pytest.fixture(scope="module")
def hostile(tmp_path_factory):
    """The benchmark's cases, their files made once."""
    return {c.name: c for c in cases(tmp_path_factory.mktemp("hostile"))}


def _names() -> list[str]:
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        return [c.name for c in cases(Path(tmp))]


def _run(case: Case, capsys) -> tuple[int, str, str]:
    try:
        status = main(list(case.argv))
    except SystemExit as exc:
        status = exc.code
    captured = capsys.readouterr()
    return status, captured.out, captured.err


@pytest.mark.parametrize("name", _names())
def test_every_hostile_case_is_one_clear_line(name, hostile, capsys):
    case = hostile[name]
    status, out, err = _run(case, capsys)
    if case.valid:
        assert status == 0, err
        if case.json_stdout:  # strict JSON: NaN and Infinity are not JSON
            json.loads(out, parse_constant=lambda c: pytest.fail(f"{c} in --json output"))
        return
    lines = [line for line in err.splitlines() if line.strip()]
    assert status == 2, (status, err)
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert case.names in lines[0]
    assert len(lines[0]) <= 2000


def test_budget_refusals_name_the_budget_and_the_fix(hostile, capsys):
    for name in ("theory delay 1e6 samples", "margin delay 2e4 samples",
                 "capture --duration 1e6", "atlas 1e7 points"):
        _, _, err = _run(hostile[name], capsys)
        assert "budget" in err
        assert "--memory-budget" in err or "--time-budget" in err or "no budget can" in err
    _, _, err = _run(hostile["atlas 1e7 points"], capsys)
    assert "--chunk I/" in err


def _options():
    parser = build_parser()
    stack = [("hapfid", parser)]
    while stack:
        prog, p = stack.pop()
        for action in p._actions:
            if isinstance(action, argparse._SubParsersAction):
                stack += [(f"{prog} {n}", sub) for n, sub in action.choices.items()]
            elif action.option_strings:
                yield prog, action


def test_no_option_takes_a_bare_int_or_float():
    # int() and float() accept nan, inf, -5 and 0 wherever they are: every number goes
    # through the shared types, which state their bounds.
    loose = [f"{prog} {a.option_strings[-1]}" for prog, a in _options() if a.type in (int, float)]
    assert loose == []


@pytest.mark.parametrize("text", ["nan", "inf", "-inf", "abc", "", "1e999"])
def test_every_number_option_refuses_non_numbers(text):
    for _, action in _options():
        if getattr(action.type, "__name__", "") in ("number", "integer"):
            with pytest.raises(argparse.ArgumentTypeError):
                action.type(text)


@given(st.text(max_size=12), st.floats(-10, 10), st.floats(0.1, 10))
def test_number_type_accepts_only_finite_values_in_range(text, low, width):
    convert = number(above=low, at_most=low + width)
    try:
        value = convert(text)
    except argparse.ArgumentTypeError as exc:
        assert "\n" not in str(exc) and len(str(exc)) < 200  # one line, the value quoted
        return
    assert math.isfinite(value) and low < value <= low + width


@given(st.text(max_size=8))
def test_integer_type_accepts_only_whole_numbers_in_range(text):
    try:
        value = integer(at_least=2, at_most=99, even=True)(text)
    except argparse.ArgumentTypeError:
        return
    assert 2 <= value <= 99 and value % 2 == 0


# --- budgets -----------------------------------------------------------------------------------
def _sampled(T: float = 1e-3, delay_s: float = 0.0) -> Scene:
    effects = {"sampling": {}, **({"delay": {"delay_s": delay_s}} if delay_s else {})}
    return Scene.from_dict({"name": "s", "device": {"mass_kg": 0.1, "damping_Ns_per_m": 0.1},
                            "environment": {"type": "spring_damper", "stiffness_N_per_m": 50.0,
                                            "damping_Ns_per_m": 1.0},
                            "render": {"sample_period_s": T}, "effects": effects})


def test_legitimate_large_work_fits_the_default_budget():
    budget = Budget.resolve()
    budget.check(loop_roots_estimate(_sampled(T=1e-9)), "T = 1 ns")  # a 1 ns verdict
    budget.check(simulation_estimate(_sampled(), 3600.0), "an hour-long capture")
    need = atlas_estimate(10**6, 400).memory_bytes  # a 10^6-point atlas, in chunks
    chunks = math.ceil(need / (budget.memory_bytes - 200e6)) + 1
    budget.check(atlas_estimate(10**6, 400, chunks), "a 10^6-point atlas")


@pytest.mark.filterwarnings("ignore::hapfid.StabilityWarning")
def test_a_raised_budget_serves_what_the_default_refuses(monkeypatch):
    work = loop_roots_estimate(_sampled(delay_s=20.0))  # 20 000 samples: hours of roots
    with pytest.raises(BudgetError, match="HAPFID_TIME_BUDGET"):
        Budget.resolve().check(work, "x")
    monkeypatch.setenv("HAPFID_TIME_BUDGET", "1000h")
    Budget.resolve().check(work, "x")
    assert Budget.resolve(time="2h").time_s == 7200


@pytest.mark.parametrize(("text", "value"), [("8GiB", 8 * 2**30), ("500MB", 5e8), ("1e9", 1e9)])
def test_sizes(text, value):
    assert parse_size(text) == value


@pytest.mark.parametrize("text", ["abc", "-1GB", "0", "nan", "5 parsecs"])
def test_bad_budgets_are_refused(text):
    with pytest.raises(BudgetError):
        parse_size(text)
    with pytest.raises(BudgetError):
        parse_duration(text)


# --- capture runs ------------------------------------------------------------------------------
def test_simultaneous_default_runs_take_different_names(tmp_path):
    from hapfid.cli.capture import _claim

    first, claim = _claim(tmp_path, None, "dev")
    second, _ = _claim(tmp_path, None, "dev")  # started while the first is recording
    assert (first, second) == ("dev0", "dev1")
    with pytest.raises(CaptureError, match="--run dev0"):
        _claim(tmp_path, "dev0", "dev")
    claim.unlink()
    assert _claim(tmp_path, None, "dev")[0] == "dev0"


# --- the scene and config doors ----------------------------------------------------------------
def test_a_valid_white_noise_scene_below_nyquist_still_loads(tmp_path):
    path = tmp_path / "ok.yaml"
    data = yaml.safe_load((ROOT / "config/scenes/fig05b_spring_damper_delay.yaml").read_text())
    data["excitation"] = {"type": "white_noise", "f_stop_hz": 499.0}
    path.write_text(yaml.safe_dump(data))
    assert load_scene(path).excitation["f_stop_hz"] == 499.0


def test_runs_zero_needs_device_captures(tmp_path, monkeypatch):
    config = yaml.safe_load((ROOT / "config/config.yaml").read_text())
    for entry in config["capture"]["scenes"]:
        entry["scene"] = str(ROOT / entry["scene"])
        entry["runs"] = 0 if "phantom" in entry["scene"] else entry["runs"]
    config["sweeps"] = {}
    monkeypatch.chdir(tmp_path)
    schema = ROOT / "workflow/schemas/config.schema.yaml"
    with pytest.raises(ConfigError, match=r"capture.scenes.2.runs: 0 simulated runs"):
        check_workflow_config(config, schema_file=schema)
    folder = tmp_path / "data/captures/phantom_open_loop"
    folder.mkdir(parents=True)
    (folder / "dev0.parquet").write_bytes(b"")
    check_workflow_config(config, schema_file=schema)


def test_a_non_utf8_config_file_is_one_line(tmp_path, capsys):
    path = tmp_path / "config.yaml"
    path.write_bytes(b"release: null\n# \xff\n")
    with pytest.raises(SystemExit) as exit_:
        config_file_door(path)
    assert exit_.value.code == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(path) in err and "UTF-8" in err


def test_budget_environment_is_read(monkeypatch):
    monkeypatch.setenv("HAPFID_MEMORY_BUDGET", "1GiB")
    assert Budget.resolve().memory_bytes == 2**30
    assert Budget.resolve(memory="2GiB").memory_bytes == 2**31
    assert os.environ["HAPFID_MEMORY_BUDGET"] == "1GiB"


def test_an_atlas_point_beyond_the_budget_is_not_advised_chunks():
    with pytest.raises(BudgetError, match="smaller --delay"):
        Budget.resolve().check(atlas_estimate(12, 50, degree=10**6), "--delay 0:1000:2")
    with pytest.raises(BudgetError, match="--chunk I/"):
        Budget.resolve().check(atlas_estimate(10**7, 100, degree=5), "--stiffness")
