"""Scene validation: every kind of bad input is refused naming the file, field and fix."""

from __future__ import annotations

import copy
import warnings

import pytest
import yaml
from conftest import ROOT

import hapfid
from hapfid import SceneError, StabilityWarning

GOOD = {
    "name": "good",
    "device": {"mass_kg": 0.1, "damping_Ns_per_m": 0.1},
    "environment": {"type": "spring_damper", "stiffness_N_per_m": 50.0, "damping_Ns_per_m": 1.0},
    "render": {"sample_period_s": 0.001},
    "effects": {"sampling": {}, "velocity_filter": {"cutoff_rad_s": 125.0},
                "delay": {"delay_s": 0.005}},
}


def with_change(path: str, value):
    data = copy.deepcopy(GOOD)
    *parents, last = path.split(".")
    node = data
    for key in parents:
        node = node[key]
    if value is KeyError:
        del node[last]
    else:
        node[last] = value
    return data


@pytest.mark.parametrize(
    ("path", "value", "field", "fix"),
    [
        ("device.mass_kg", -0.1, "device.mass_kg", "> 0"),
        ("device.mass_kg", KeyError, "device", "add it"),
        ("environment.type", "wall", "environment.type", "choose one of"),
        ("effects.velocity_filter", {"cutoff_rad_s": 0.0}, "effects.velocity_filter.cutoff_rad_s",
         "> 0"),
        ("effects.velocity_filter", {"cutoff_hz": -3.0}, "effects.velocity_filter.cutoff_hz",
         "> 0"),
        ("effects.velocity_filter", {}, "effects.velocity_filter", "exactly one"),
        ("effects.reverb", {}, "effects.reverb", "known effects"),
        ("effects.delay", {"delay_s": 0.0025}, "effects.delay.delay_s", "whole number"),
        ("effects.delay", {}, "effects.delay", "add it"),
        ("environment.stiffness_N_per_m", KeyError, "environment.stiffness_N_per_m",
         "required for a spring_damper"),
        ("device.mass_g", 94, "device", "remove or rename"),
    ],
)
def test_bad_scene_file_is_refused_with_file_field_and_fix(tmp_path, path, value, field, fix):
    scene_file = tmp_path / "bad.yaml"
    scene_file.write_text(yaml.safe_dump(with_change(path, value)))
    with pytest.raises(SceneError) as info:
        hapfid.load_scene(scene_file)
    message = str(info.value)
    assert str(scene_file) in message
    assert field in message
    assert fix in message


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(SceneError, match="not found"):
        hapfid.load_scene(tmp_path / "nope.yaml")
    bad = tmp_path / "broken.yaml"
    bad.write_text("device: [1, 2\n")
    with pytest.raises(SceneError, match="not valid YAML"):
        hapfid.load_scene(bad)
    with pytest.raises(SceneError, match="must be a mapping"):
        hapfid.Scene.from_dict([1, 2])


def test_delay_need_not_be_whole_samples_without_sampling():
    data = with_change("effects.delay", {"delay_s": 0.0025})
    del data["effects"]["sampling"]
    assert hapfid.Scene.from_dict(data).delay_s == 0.0025


def test_stability_boundary_warns_and_names_it():
    data = with_change("effects.delay", {"delay_s": 0.030})
    with pytest.warns(StabilityWarning, match=r"K \(T/2 \+ t_d\) < b \+ B"):
        hapfid.Scene.from_dict(data)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        hapfid.Scene.from_dict(GOOD)


def test_from_dict_round_trip_and_accessors():
    scene = hapfid.Scene.from_dict(GOOD)
    assert hapfid.Scene.from_dict(scene.to_dict()) == scene
    assert scene.total_delay_s == pytest.approx(0.0055)
    assert scene.cutoff_rad_s == 125.0
    assert scene.effect_names == ("sampling", "velocity_filter", "delay")
    assert scene.is_linear
    hz = hapfid.Scene.from_dict(with_change("effects.velocity_filter", {"cutoff_hz": 150.0}))
    assert hz.cutoff_rad_s == pytest.approx(2 * 3.141592653589793 * 150.0)


def test_no_effects_means_no_filter_and_no_delay():
    data = copy.deepcopy(GOOD)
    data["effects"] = {}
    scene = hapfid.Scene.from_dict(data)
    assert scene.cutoff_rad_s == float("inf") and scene.total_delay_s == 0.0


def test_variants_and_with_values():
    data = copy.deepcopy(GOOD)
    data["variants"] = [{"label": "a", "id": "td00ms", "set": {"effects.delay.delay_s": 0.0}},
                        {"label": "b", "set": {"effects.velocity_filter": None}}]
    scene = hapfid.Scene.from_dict(data)
    (la, a), (lb, b) = scene.variants()
    assert (la, a.name, a.delay_s) == ("a", "good-td00ms", 0.0)
    assert b.name == "good" and not b.has("velocity_filter")
    assert scene.variant("good-td00ms") == a
    with pytest.raises(SceneError, match="no variant"):
        scene.variant("good-zz")
    with pytest.raises(SceneError, match="device.mass_kg"):
        scene.with_values({"device.mass_kg": 0})


@pytest.mark.parametrize("path", sorted((ROOT / "config" / "scenes").glob("*.yaml")),
                         ids=lambda p: p.name)
def test_shipped_scenes_are_valid(path):
    scene = hapfid.load_scene(path)
    assert list(scene.variants())
