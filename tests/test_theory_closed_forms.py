"""Closed-loop impedance against the paper's closed forms, with explicit tolerances."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from conftest import make_scene

import hapfid
from hapfid.theory import (
    PoleWarning,
    damper_low_frequency_mass,
    low_frequency_damping,
    stiffness_bandwidth,
)


def eq6_expanded(scene, w):
    """Paper eq. 6, typed in as printed (expanded form), for a hand-derived comparison."""
    s = 1j * w
    m, b, K, B, w0 = scene.m, scene.b, scene.K, scene.B, scene.cutoff_rad_s
    d = np.exp(-1j * w * scene.total_delay_s)
    num = m * s**3 + (m * w0 + b) * s**2 + (b * w0 + (B * w0 + K) * d) * s + K * w0 * d
    return num / (s * (s + w0))


def eq5_expanded(scene, w):
    s = 1j * w
    m, b, B, w0 = scene.m, scene.b, scene.B, scene.cutoff_rad_s
    d = np.exp(-1j * w * scene.total_delay_s)
    return (m * s**2 + (m * w0 + b) * s + (b + B * d) * w0) / (s + w0)


def eq3_expanded(scene, w):
    s = 1j * w
    d = np.exp(-1j * w * scene.total_delay_s)
    return (scene.m * s**2 + scene.b * s + scene.K * d) / s


W = np.geomspace(0.1, 1000.0, 500)


@pytest.mark.parametrize("delay_s", [0.0, 0.005, 0.015])
@pytest.mark.parametrize("cutoff", [10.0, 125.0, 1000.0])
def test_spring_damper_matches_eq6(delay_s, cutoff):
    scene = make_scene(cutoff_rad_s=cutoff, delay_s=delay_s)
    np.testing.assert_allclose(hapfid.closed_loop_impedance(scene, W), eq6_expanded(scene, W),
                               rtol=1e-10)


@pytest.mark.parametrize("delay_s", [0.0, 0.02])
def test_damper_matches_eq5(delay_s):
    scene = make_scene(env="damper", cutoff_rad_s=11.0, delay_s=delay_s)
    np.testing.assert_allclose(hapfid.closed_loop_impedance(scene, W), eq5_expanded(scene, W),
                               rtol=1e-12)


@pytest.mark.parametrize("delay_s", [0.0, 0.008])
def test_spring_matches_eq3(delay_s):
    scene = make_scene(env="spring", K=10.0, cutoff_rad_s=None, delay_s=delay_s)
    np.testing.assert_allclose(hapfid.closed_loop_impedance(scene, W), eq3_expanded(scene, W),
                               rtol=1e-12)


@pytest.mark.parametrize(("env", "K", "B"), [("spring", 10, 0), ("damper", 0, 1),
                                             ("spring_damper", 50, 1)])
def test_no_effects_is_the_ideal_display(env, K, B):
    scene = make_scene(env=env, K=K, B=B, cutoff_rad_s=None, delay_s=None, sampling=False)
    s = 1j * W
    np.testing.assert_allclose(hapfid.closed_loop_impedance(scene, W),
                               scene.m * s + scene.b + K / s + B, rtol=1e-14)


@pytest.mark.parametrize("delay_s", [0.0, 0.005, 0.010, 0.015])
def test_low_frequency_damping_is_b_plus_B_minus_K_tau(delay_s):
    scene = make_scene(cutoff_rad_s=1000.0, delay_s=delay_s)
    w = np.array([1e-3])
    ed = hapfid.effective_impedances(hapfid.closed_loop_impedance(scene, w), w).ED[0]
    assert ed == pytest.approx(low_frequency_damping(scene), rel=1e-6)
    assert low_frequency_damping(scene) == pytest.approx(1.1 - 50 * (0.0005 + delay_s))


@pytest.mark.parametrize("K", [10.0, 50.0, 200.0])
def test_low_frequency_stiffness_is_K(K):
    scene = make_scene(K=K, delay_s=0.005)
    w = np.array([1e-2])
    es = hapfid.effective_impedances(hapfid.closed_loop_impedance(scene, w), w).ES[0]
    assert es == pytest.approx(K, rel=1e-4)


@pytest.mark.parametrize(("K", "m"), [(10.0, 0.1), (50.0, 0.1), (50.0, 0.094), (400.0, 0.5)])
def test_stiffness_bandwidth_is_where_ES_vanishes(K, m):
    # Ideal spring: Im Z = m w - K / w changes sign exactly at sqrt(K/m).
    scene = make_scene(env="spring", K=K, m=m, cutoff_rad_s=None, delay_s=None, sampling=False)
    w = np.geomspace(0.1, 1e4, 20001)
    es = hapfid.effective_impedances(hapfid.closed_loop_impedance(scene, w), w).ES
    crossing = w[np.flatnonzero(np.diff(np.sign(es)))[0]]
    assert crossing == pytest.approx(stiffness_bandwidth(scene), rel=1e-3)


@pytest.mark.parametrize(("cutoff", "delay_s"), [(125.0, 0.0), (125.0, 0.005), (1000.0, 0.010)])
def test_stiffness_bandwidth_with_filter_and_delay(cutoff, delay_s):
    # Filter and delay lag the damper path, whose imaginary part -B w (1/w0 + tau) reads as a
    # mass reduction, and the delayed spring's in-phase part is K cos(w tau): ES vanishes at the
    # fixed point w = sqrt(K cos(w tau) / (m - B (1/w0 + tau))), near sqrt(K/m).
    scene = make_scene(cutoff_rad_s=cutoff, delay_s=delay_s)
    w = np.geomspace(1, 1000, 20001)
    es = hapfid.effective_impedances(hapfid.closed_loop_impedance(scene, w), w).ES
    crossing = w[np.flatnonzero(np.diff(np.sign(es)))[0]]
    m_eff = scene.m - scene.B * (1 / cutoff + scene.total_delay_s)
    expected = stiffness_bandwidth(scene)
    for _ in range(20):
        expected = np.sqrt(scene.K * np.cos(expected * scene.total_delay_s) / m_eff)
    assert crossing == pytest.approx(expected, rel=0.01)
    assert crossing == pytest.approx(stiffness_bandwidth(scene), rel=0.10)


@pytest.mark.parametrize("delay_s", [0.0, 0.01, 0.03])
def test_damper_low_frequency_mass_reduced_by_B_tau(delay_s):
    scene = make_scene(env="damper", cutoff_rad_s=1000.0, delay_s=delay_s)
    w = np.array([1e-2])
    em = hapfid.effective_impedances(hapfid.closed_loop_impedance(scene, w), w).EM[0]
    assert em == pytest.approx(damper_low_frequency_mass(scene), rel=1e-5)


def test_damper_damping_below_and_above_cutoff():
    scene = make_scene(env="damper", cutoff_rad_s=10.0, delay_s=None, sampling=False)
    w = np.array([1e-3, 1e4])
    ed = hapfid.effective_impedances(hapfid.closed_loop_impedance(scene, w), w).ED
    assert ed[0] == pytest.approx(scene.b + scene.B, rel=1e-6)
    assert ed[1] == pytest.approx(scene.b, rel=1e-5)


def test_pole_at_zero_warns_and_is_infinite():
    scene = make_scene()
    with pytest.warns(PoleWarning):
        Z = hapfid.closed_loop_impedance(scene, np.array([0.0, 1.0]))
    assert np.isinf(Z[0]) and np.isfinite(Z[1])


def test_damper_at_zero_is_finite_without_warning():
    scene = make_scene(env="damper", cutoff_rad_s=100.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Z = hapfid.closed_loop_impedance(scene, 0.0)
    assert complex(Z) == pytest.approx(scene.b + scene.B)


@pytest.mark.parametrize("model", ["continuous", "hybrid"])
def test_shapes_and_dtypes(model):
    scene = make_scene()
    assert hapfid.closed_loop_impedance(scene, np.ones(1), model).shape == (1,)
    assert hapfid.closed_loop_impedance(scene, np.empty((0,)), model).shape == (0,)
    grid = np.geomspace(1, 100, 12).reshape(3, 4)
    Z = hapfid.closed_loop_impedance(scene, grid, model)
    assert Z.shape == (3, 4) and Z.dtype == complex
    z32 = hapfid.closed_loop_impedance(scene, grid.astype(np.float32), model)
    np.testing.assert_allclose(z32, Z, rtol=1e-6)


def test_unknown_model_is_refused():
    with pytest.raises(ValueError, match="model must be"):
        hapfid.closed_loop_impedance(make_scene(), 1.0, "laplace")
