"""The `displays:` section through the scene door at parse time (hapfid.display_scenes).

Every case is refused by the function the workflow calls when it is parsed, with the message
`hapfid margin FILE` gives; three are run through `snakemake -n` as well (decision 0175).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from conftest import copy_workflow, run_snakemake
from hypothesis import given, settings
from hypothesis import strategies as st

from hapfid.cli import main
from hapfid.display_scenes import display_scenes
from hapfid.exceptions import ConfigError

BODY = """\
device: {mass_kg: 0.15, damping_Ns_per_m: 0.2}
environment: {type: spring_damper, stiffness_N_per_m: 300.0, damping_Ns_per_m: 0.5}
render: {sample_period_s: 0.0005}
effects: {sampling: {}, velocity_filter: {cutoff_hz: 30.0}}
band: {omega_min_rad_s: 1.0, omega_max_rad_s: 1000.0}
"""
ON = "variants:\n  - {id: on, label: 'K = 100', set: {environment.stiffness_N_per_m: 100.0}}\n"


def _scene(folder: Path, file: str, name: str, extra: str = "", body: str = BODY) -> str:
    path = folder / file
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(f"name: {name}\n{body}{extra}".encode("latin-1"))
    return str(path.relative_to(folder))


def _cli_message(path: str, capsys) -> str:
    """What `hapfid margin FILE` says of a bad scene file (without its `hapfid margin: `)."""
    capsys.readouterr()
    assert main(["margin", path]) != 0
    line = capsys.readouterr().err.strip()
    assert line.startswith("hapfid margin: ") and "\n" not in line
    return line.removeprefix("hapfid margin: ")


def _refused(paths: list[str]) -> str:
    with pytest.raises(ConfigError) as info:
        display_scenes(paths)
    message = str(info.value)
    assert "\n" not in message and "Traceback" not in message
    return message


# Scenes `hapfid margin` refuses: the door refuses them with the same message.
BAD_SCENES = {
    "escape": ("name: ../../escape", BODY),  # a name that is not one folder
    "dot": ("name: ..", BODY),
    "latin1": ("name: caf\xe9", BODY),  # not UTF-8: the file is named
    "typo": ("name: typo", BODY.replace("environment", "enviroment")),
    "duplicate_key": ("name: dup", BODY + "name: dup2\n"),
    "nan": ("name: nan", BODY.replace("0.15", ".nan")),
}


@pytest.mark.parametrize("case", sorted(BAD_SCENES))
def test_a_scene_the_cli_refuses_is_refused_with_its_message(case, tmp_path, monkeypatch,
                                                            capsys):
    monkeypatch.chdir(tmp_path)
    head, body = BAD_SCENES[case]
    good = _scene(tmp_path, "lab/good.yaml", "good")
    (tmp_path / "lab" / "bad.yaml").write_bytes(f"{head}\n{body}".encode("latin-1"))
    message = _refused([good, "lab/bad.yaml"])
    assert message.startswith("displays.scenes.1: ")
    assert _cli_message("lab/bad.yaml", capsys) in message
    assert "lab/bad.yaml" in message


def test_variant_ids_are_yaml_1_2_strings(tmp_path, monkeypatch):
    # `id: on` is the string "on" (YAML 1.2), as for `hapfid capture --variant on`; a YAML 1.1
    # reader made it True and the condition "von-True", whose captures nobody estimated
    monkeypatch.chdir(tmp_path)
    path = _scene(tmp_path, "on.yaml", "von", ON)
    listed = display_scenes([path])
    assert listed.scenes == {"von": "on.yaml"}
    assert listed.conditions == {"von-on": "von"}


@pytest.mark.parametrize("case", ["same_name", "same_file", "same_condition", "same_id"])
def test_names_that_would_collide_are_refused_naming_both(case, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    first = _scene(tmp_path, "a/twin.yaml", "twin", ON)
    second = {
        "same_name": lambda: _scene(tmp_path, "b/twin.yaml", "twin"),
        "same_file": lambda: "./a/../a/twin.yaml",
        # "twin-on" is also the variant `on` of twin
        "same_condition": lambda: _scene(tmp_path, "b/twin_on.yaml", "twin-on"),
        "same_id": lambda: _scene(tmp_path, "b/ids.yaml", "ids", ON + ON[ON.index("  -"):]),
    }[case]()
    message = _refused([first, second])
    if case == "same_id":  # the scene door itself refuses two variants with one id
        assert message.startswith(f"displays.scenes.1: {second}: field variants.1.id")
        assert "is also the id of variants.0" in message
        return
    assert message.startswith(f"displays.scenes.1 ({second})")
    assert "displays.scenes.0 (a/twin.yaml)" in message
    assert {"same_name": "both named 'twin'", "same_file": "list it once",
            "same_condition": "variant named 'twin-on'"}[case] in message


# names near the safe ones: path separators, dots, dashes, and any text
NAMES = st.one_of(st.from_regex(r"[A-Za-z0-9._/\\-]{1,8}", fullmatch=True), st.text(max_size=8))


@settings(max_examples=30, deadline=None)
@given(name=NAMES, variant=NAMES)
def test_every_accepted_name_is_one_folder(name, variant, tmp_path_factory):
    folder = tmp_path_factory.getbasetemp()
    path = folder / "fuzz_scene.yaml"
    extra = f"variants:\n  - {{id: {json.dumps(variant)}, label: v, set: {{}}}}\n"
    path.write_text(f"name: {json.dumps(name)}\n{BODY}{extra}")
    try:
        listed = display_scenes([str(path)])
    except ConfigError as exc:
        assert str(exc).startswith("displays.scenes.0") and "\n" not in str(exc)
        return
    for display, under in [*((d, "results/displays") for d in listed.scenes),
                           *((c, "data/captures") for c in listed.conditions)]:
        root = (folder / under).resolve()
        assert (root / display).resolve().parent == root, display


def test_a_relative_path_is_read_from_the_working_directory(tmp_path, monkeypatch):
    root = tmp_path / "project"
    root.mkdir()
    monkeypatch.chdir(root)
    _scene(tmp_path, "lab/mine.yaml", "mine")  # beside the project, not in it
    absolute = tmp_path / _scene(tmp_path, "abs/lab.yaml", "absolute")
    home = tmp_path / "home"
    monkeypatch.setenv("HOME", str(home))
    _scene(home, "lab/home.yaml", "at_home")
    listed = display_scenes(["../lab/mine.yaml", str(absolute), "~/lab/home.yaml"])
    assert listed.scenes == {"mine": "../lab/mine.yaml", "absolute": str(absolute),
                             "at_home": str(home / "lab" / "home.yaml")}
    message = _refused(["lab/mine.yaml"])  # from the project root, there is no such file
    assert message == (f"displays.scenes.0 (lab/mine.yaml): scene file not found: a relative "
                       f"path is read from the workflow's working directory {os.getcwd()} "
                       "(give the path from there, or an absolute one)")
    nowhere = str(tmp_path / "nowhere.yaml")
    assert _refused([nowhere]) == (f"displays.scenes.0 ({nowhere}): scene file not found "
                                   "(check the path)")
    for path in ("x" * 5000 + ".yaml", "a\0b.yaml"):  # too long to stat; a NUL byte
        message = _refused([path])
        assert "scene file not found" in message and "give the path from there" in message
        assert len(message) < 600


# --- through `snakemake -n`, in a copy of the tree -------------------------------------
@pytest.fixture(scope="module")
def tree(tmp_path_factory) -> Path:
    return copy_workflow(tmp_path_factory.mktemp("display_door") / "tree")


@pytest.mark.slow
def test_a_typo_fails_the_dry_run_with_the_cli_message(tree, monkeypatch, capsys):
    monkeypatch.chdir(tree)
    _scene(tree, "lab/typo.yaml", "typo", body=BODY.replace("environment", "enviroment"))
    # outputs of an earlier good run of that display
    earlier = tree / "results" / "displays" / "typo" / "margin.json"
    earlier.parent.mkdir(parents=True)
    earlier.write_text('{"stable": true}\n')
    expected = "hapfid: invalid configuration: displays.scenes.0: " + _cli_message(
        "lab/typo.yaml", capsys)
    for args in (["-n"], ["--cores", "1"]):
        res = run_snakemake(tree, "displays", *args, "--config",
                            "displays={scenes: [lab/typo.yaml]}", "release=door", timeout=120)
        assert res.returncode == 1
        assert expected in res.stderr.splitlines(), res.stderr[-2000:]
        assert "Traceback" not in res.stderr and "Error in rule" not in res.stderr
        assert "Job stats" not in res.stdout + res.stderr  # refused before any job
    assert earlier.read_text() == '{"stable": true}\n'


@pytest.mark.slow
def test_the_dry_run_plans_the_estimate_of_variant_on(tree):
    lab = tree.parent / "lab"  # outside the tree, given relative to it
    _scene(lab, "on.yaml", "von", ON)
    capture = tree / "data" / "captures" / "von-on" / "dev0.parquet"  # listed, not read, by -n
    capture.parent.mkdir(parents=True, exist_ok=True)
    capture.touch()
    res = run_snakemake(tree, "displays", "-n", "--config", "displays={scenes: [../lab/on.yaml]}",
                        "release=door", timeout=120)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "results/displays/von/measured_von-on.pdf" in res.stdout + res.stderr
