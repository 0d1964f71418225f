"""The accuracy atlas (hapfid.atlas): points against individual fits, boundaries against
time-domain simulation, design answers, the command line."""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest
from conftest import ROOT

import hapfid
from hapfid import atlas as atlas_module
from hapfid.atlas import accuracy_atlas, atlas_scene, design_limits, join_atlas, parse_range
from hapfid.characterize import SolverFallbackWarning, characterization_grid, fit_mbk
from hapfid.theory import closed_loop_impedance
from hapfid.theory.closed_forms import low_frequency_damping
from hapfid.theory.stability import is_stable

SCENE = ROOT / "config/scenes/fig08b_delay_damping.yaml"
BAND = (2 * np.pi * 0.1, 2 * np.pi * 25.0)
POINTS = 300
pytestmark = pytest.mark.filterwarnings(
    "ignore::hapfid.exceptions.CharacterizationWarning",
    "ignore::hapfid.exceptions.StabilityWarning",
)


@pytest.fixture(scope="module")
def scene():
    return hapfid.load_scene(SCENE)


@pytest.fixture(scope="module")
def atlas(scene):
    # Spans the stability boundary (K tau > b + B at the large-K, small-B corner).
    return accuracy_atlas(scene, np.geomspace(10, 3000, 7), np.linspace(0.0, 4.0, 5),
                          band_rad_s=BAND, n_points=POINTS, weight="per_decade",
                          knobs={"delay_s": [0.0, 0.01]}, workers=1)


def test_atlas_has_every_point_and_column(atlas):
    assert len(atlas) == 7 * 5 * 2
    for col in ("delay_s", "K_N_per_m", "B_Ns_per_m", "K_fit_N_per_m", "B_fit_Ns_per_m",
                "M_fit_kg", "ade", "rel_stiffness_error", "rel_damping_error", "stable",
                "passive_in_band", "B_closed_form_Ns_per_m", "certified", "solver"):
        assert col in atlas.columns
    assert atlas["affine_impedance"].all()
    assert atlas["stable"].any() and not atlas["stable"].all()  # the map spans the boundary


def test_random_atlas_points_agree_with_individual_cvxpy_fits(atlas, scene):
    rng = np.random.default_rng(16)
    omega = characterization_grid(BAND, POINTS)
    for i in rng.choice(len(atlas), size=8, replace=False):
        row = atlas.iloc[i]
        point = atlas_scene(scene, row.K_N_per_m, row.B_Ns_per_m, {"delay_s": row.delay_s})
        Z = closed_loop_impedance(point, omega)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SolverFallbackWarning)
            warnings.filterwarnings("ignore", "Solution may be inaccurate", UserWarning)
            ref = fit_mbk(Z, omega, "per_decade", BAND, method="cvxpy")
        got = np.array([row.M_fit_kg, row.B_fit_Ns_per_m, row.K_fit_N_per_m])
        mag = np.abs(Z)
        scale = np.array([np.mean(mag / omega), np.mean(mag), np.mean(mag * omega)])
        tol = 1e-5 * np.abs(ref.params) + 1e-8 * scale
        assert np.all(np.abs(got - np.asarray(ref.params)) <= tol), (row.to_dict(), ref)
        assert row.ade <= ref.ade * (1 + 1e-9) + 1e-15
        # The verdicts and the closed form, point by point.
        assert bool(row.stable) == bool(is_stable(point))
        assert bool(row.passive_in_band) == bool(np.all(Z.real >= 0))
        assert row.B_closed_form_Ns_per_m == pytest.approx(low_frequency_damping(point))


def _peak_position(scene, K, B, delay_s, seconds=4.0):
    point = atlas_scene(scene, K, B, {"delay_s": delay_s})
    point = point.with_values({"effects.noise": None})
    n = int(round(seconds / point.sample_period_s))
    force = np.zeros(n)
    force[:10] = 1.0  # a short push, then the display on its own
    v = np.asarray(hapfid.simulate(point, force=force).column("position_m"))
    tail = np.abs(v[n // 2:])
    return float(np.abs(v[: n // 10]).max()), float(tail.max())


def test_the_stability_boundary_agrees_with_time_domain_simulation(atlas, scene):
    # Points on both sides, nearest the boundary first: bounded (decaying) inside, growing
    # outside.
    # (Nearest with |z|max at least 1e-3 from 1: a pole at 1 + 1e-5 needs 1e5 samples to
    # show.)
    rows = atlas.assign(d=np.abs(atlas["max_pole_modulus"] - 1)).sort_values("d")
    rows = rows[rows.d >= 1e-3]
    inside = rows[rows.stable].head(2)
    outside = rows[~rows.stable].head(2)
    assert len(inside) and len(outside)
    for _, row in inside.iterrows():
        early, late = _peak_position(scene, row.K_N_per_m, row.B_Ns_per_m, row.delay_s)
        assert late <= early
    for _, row in outside.iterrows():
        early, late = _peak_position(scene, row.K_N_per_m, row.B_Ns_per_m, row.delay_s, 20.0)
        assert late > 10 * early


def test_parse_range():
    np.testing.assert_allclose(parse_range("1:3:3"), [1, 2, 3])
    np.testing.assert_allclose(parse_range("1:100:3:log"), [1, 10, 100])
    np.testing.assert_allclose(parse_range("0.5,2"), [0.5, 2])
    with pytest.raises(hapfid.HapfidError, match="MIN:MAX:N"):
        parse_range("1:2")


def test_design_answers_hold_and_one_step_beyond_fails(scene):
    answer = design_limits(scene, 25.0, 1.5, tolerance=0.1, band_rad_s=BAND, n_points=POINTS)
    assert answer["check_delay"]["ok"]
    T = scene.sample_period_s
    from hapfid.atlas import _point_verdict

    beyond = _point_verdict(scene, 25.0, 1.5, {"delay_s": answer["largest_delay_s"] + T},
                            0.1, BAND, POINTS, "linear", "continuous")
    assert not beyond["ok"]
    # The paper's damping loss K tau: at the largest delay the loss is about the tolerance.
    assert 25.0 * answer["largest_delay_s"] == pytest.approx(0.1 * 1.5, abs=25.0 * T)
    low, high = answer["cutoff_range_rad_s"]
    assert low < scene.cutoff_rad_s < high
    assert all(c["ok"] for c in answer["check_cutoff"])


def test_atlas_command_writes_the_table(tmp_path):
    from hapfid.cli import main

    out = tmp_path / "atlas.parquet"
    code = main(["atlas", str(SCENE), "--stiffness", "10:100:3", "--damping", "0.5:2:2",
                 "--delay", "0,0.002", "--points", "200", "--figure", "-o", str(out)])
    assert code == 0
    table = pd.read_parquet(out)
    assert len(table) == 12 and table["certified"].dtype == bool
    for setting in ("delay_s0", "delay_s0p002"):  # one figure per knob setting
        assert (tmp_path / f"atlas-{setting}.pdf").is_file()
        assert (tmp_path / f"atlas-{setting}.png").is_file()


def test_chunks_concatenate_to_the_map(scene):
    kwargs = dict(band_rad_s=BAND, n_points=200, knobs={"delay_s": [0.0, 0.005]}, workers=1)
    grid = ([20.0, 80.0, 300.0], [0.5, 2.0])
    whole = accuracy_atlas(scene, *grid, **kwargs)
    parts = [accuracy_atlas(scene, *grid, chunk=(i, 5), **kwargs) for i in range(5)]
    joined = join_atlas(parts[::-1])  # any order
    assert len(joined) == len(whole) == 12 and joined.attrs["chunk"] == [0, 1]
    cols = ["delay_s", "K_N_per_m", "B_Ns_per_m", "K_fit_N_per_m", "B_fit_Ns_per_m", "ade"]
    np.testing.assert_allclose(joined[cols].to_numpy(), whole[cols].to_numpy(), rtol=1e-12)
    with pytest.raises(hapfid.HapfidError, match="chunk"):
        accuracy_atlas(scene, *grid, chunk=(5, 5), **kwargs)
    with pytest.raises(hapfid.HapfidError, match=r"chunks \[0, 1, 3, 4\] of 5"):
        join_atlas(parts[:2] + parts[3:])
    other = accuracy_atlas(scene, *grid, chunk=(2, 5), **{**kwargs, "n_points": 100})
    with pytest.raises(hapfid.HapfidError, match="another map.*n_points"):
        join_atlas([*parts[:2], other, *parts[3:]])


@pytest.mark.parametrize("workers", [2, 3])
def test_the_map_does_not_depend_on_the_number_of_processes(scene, monkeypatch, workers):
    # A Newton batch's last bits depend on the other points in it, so the map is cut into
    # blocks by size alone (decision 0142): 1000 points in blocks of at most 400 are three
    # blocks, fitted in this process, in two processes or in three, with the same bits.
    monkeypatch.setattr(atlas_module, "BLOCK_POINTS", 400)
    kwargs = dict(band_rad_s=BAND, n_points=60)
    grid = (np.geomspace(10, 300, 40), np.linspace(0.5, 3.0, 25))
    one = accuracy_atlas(scene, *grid, workers=1, **kwargs)
    many = accuracy_atlas(scene, *grid, workers=workers, **kwargs)
    assert one.drop(columns="solver").equals(many.drop(columns="solver"))
    assert (one["solver"] == many["solver"]).all()


def test_blocks_depend_on_the_map_size_alone():
    # the paper display's 3060 points per delay: two blocks of 1530, the release's split
    blocks = atlas_module._blocks(3060)
    assert [b.size for b in blocks] == [1530, 1530]
    assert np.array_equal(np.concatenate(blocks), np.arange(3060))
    assert len(atlas_module._blocks(atlas_module.BLOCK_POINTS)) == 1
    assert len(atlas_module._blocks(atlas_module.BLOCK_POINTS + 1)) == 2
