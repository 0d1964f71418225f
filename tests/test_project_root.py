"""One project root for the CLI and the workflow (hapfid.project, decision 0183)."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import ROOT

from hapfid.capture.session import DeviceRun, device_plan
from hapfid.cli import main
from hapfid.project import ROOT_ENV, find_project

SCENE = ROOT / "config" / "scenes" / "phantom_open_loop.yaml"
BENCH = """\
name: bench
device: {mass_kg: 0.1, damping_Ns_per_m: 0.1}
environment: {type: spring_damper, stiffness_N_per_m: 50.0, damping_Ns_per_m: 1.0}
render: {sample_period_s: 0.001}
effects: {sampling: {}}
excitation: {type: white_noise, amplitude_N: 1.0, duration_s: 5.0, seed: 1}
band: {omega_min_rad_s: 5.0, omega_max_rad_s: 300.0}
"""


def _project(path: Path) -> Path:
    (path / "config").mkdir(parents=True)
    (path / "config" / "config.yaml").write_text("release: null\n")
    return path.resolve()


def test_the_order_root_variable_nearest_source_tree_current(tmp_path):
    a, b = _project(tmp_path / "a"), _project(tmp_path / "b")
    deep = a / "notes" / "day1"
    deep.mkdir(parents=True)
    plain = tmp_path / "plain"
    plain.mkdir()
    env = {ROOT_ENV: str(b)}
    assert find_project(str(a), cwd=plain, environ=env).root == a  # --root first
    assert find_project(cwd=deep, environ=env) == find_project(cwd=plain, environ=env)
    assert find_project(cwd=plain, environ=env).how == f"${ROOT_ENV}"
    found = find_project(cwd=deep, environ={})
    assert (found.root, found.how) == (a, "found above the current folder")
    assert find_project(cwd=a, environ={}).how == "the current folder"
    # outside every project: the source tree hapfid runs from (this clone) ...
    found = find_project(cwd=plain, environ={})
    assert (found.root, found.how) == (ROOT.resolve(), "the hapfid source tree")
    assert found.captures("x") == ROOT.resolve() / "data" / "captures" / "x"
    assert found.displays("x") == ROOT.resolve() / "results" / "displays" / "x"
    # a relative --root is relative to the current folder
    assert find_project("../a", cwd=plain, environ={}).root == a


def test_an_explicit_root_must_be_a_project(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"--root = .*: no config/config.yaml in"):
        find_project(tmp_path, environ={})
    with pytest.raises(FileNotFoundError, match=r"\$HAPFID_ROOT = .*: no config/config.yaml"):
        find_project(cwd=tmp_path, environ={ROOT_ENV: str(tmp_path / "nope")})


def test_cli_commands_write_into_the_project_from_anywhere(tmp_path, monkeypatch, capsys):
    project = _project(tmp_path / "lab")
    scene = tmp_path / "scenes" / "bench.yaml"
    scene.parent.mkdir()
    scene.write_text(BENCH)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    root = ["--root", str(project)]
    assert main(["capture", "--scene", str(scene), "--simulate", *root]) == 0
    err = capsys.readouterr().err
    capture = project / "data" / "captures" / "bench" / "clisim0.parquet"
    assert f"project: {project} (--root)" in err and f"into {capture}" in err
    assert capture.is_file()
    assert main(["margin", str(scene), *root]) == 0
    out = capsys.readouterr().out
    assert str(project / "results" / "displays" / "bench" / "margin.json") in out
    assert main(["estimate", "--scene", str(scene), *root]) == 0
    captured = capsys.readouterr()
    assert f"bench: 1 capture(s) in {capture.parent}/" in captured.err
    assert str(project / "results" / "displays" / "bench" / "estimates" / "bench.parquet"
               ) in captured.out
    assert list(elsewhere.iterdir()) == []  # nothing where the user stood
    # a root that is not a project: refused before anything is written
    assert main(["theory", str(scene), "--root", str(elsewhere)]) == 2
    assert "no config/config.yaml" in capsys.readouterr().err
    assert main(["estimate"]) == 2
    assert "give capture files, or --scene SCENE" in capsys.readouterr().err


def test_device_plan_one_variant_per_entry():
    fig07 = ROOT / "config" / "scenes" / "fig07_spring_damper_delay.yaml"
    assert device_plan([{"scene": str(SCENE)}], runs=2) == [
        DeviceRun(str(SCENE), "phantom_open_loop", 2)]
    plan = device_plan([{"scene": str(fig07), "variant": "td05ms", "runs": None},
                        {"scene": str(SCENE), "runs": 3}], runs=1)
    assert [(p.scene_name, p.runs) for p in plan] == [
        ("fig07_spring_damper_delay-td05ms", 1), ("phantom_open_loop", 3)]
    assert [str(p) for p in plan[1].paths("caps")] == [
        f"caps/phantom_open_loop/dev{k}.parquet" for k in range(3)]
    with pytest.raises(ValueError, match=r"has 3 variants .*a device renders one at a time"):
        device_plan([{"scene": str(fig07)}])
    with pytest.raises(ValueError, match=r"no variant 'td99ms'"):
        device_plan([{"scene": str(fig07), "variant": "td99ms"}])
    with pytest.raises(ValueError, match="listed twice"):
        device_plan([{"scene": str(SCENE)}, {"scene": str(SCENE)}])
