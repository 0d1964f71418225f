"""Simulator: the two paths agree, the loop is the held-force hybrid model, effects act."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import make_scene
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal

import hapfid
from hapfid.capture.logs import FLAG_SATURATED
from hapfid.effects import REGISTRY, SimContext
from hapfid.simulation import LoopPolynomials, Plant, excitation_force
from hapfid.simulation.core import _stages


def _with(scene, **effects):
    data = scene.to_dict()
    data["effects"] = {**data.get("effects", {}), **effects}
    return hapfid.Scene.from_dict(data)


def _sine_impedance(scene, f_hz, n=20000):
    """F / (jw X) at f_hz from the steady-state half of a held-sine run."""
    T = scene.sample_period_s
    w = 2 * np.pi * f_hz
    k = np.arange(n)
    cap = hapfid.simulate(scene, force=np.sin(w * k * T))
    tail = slice(n // 2, n)
    e = np.exp(-1j * w * k[tail] * T)
    F = np.sum(cap.column("force_exogenous_N")[tail] * e)
    X = np.sum(cap.column("position_m")[tail] * e)
    return F / (1j * w * X), w


@pytest.mark.parametrize("delay_s", [0.0, 0.005, 0.010])
@pytest.mark.parametrize("f_hz", [0.5, 3.0, 25.0, 150.0])
def test_sinusoid_matches_hybrid_held_theory(delay_s, f_hz):
    scene = make_scene(m=0.094, b=0.10, K=50.0, B=1.0, cutoff_rad_s=125.0, delay_s=delay_s)
    Z, w = _sine_impedance(scene, f_hz)
    held = complex(hapfid.closed_loop_impedance(scene, w, "hybrid", human_force="held"))
    cont = complex(hapfid.closed_loop_impedance(scene, w, "hybrid"))
    assert abs(Z - held) / abs(held) < 1e-8
    # ... and not the continuous-force model, which differs by ~K T/2 of damping.
    assert abs(Z - cont) / abs(cont) > 1e-4


@pytest.mark.parametrize(
    "extra",
    [{}, {"noise": {"std_m": 1e-5}}],
    ids=["plain", "sensor_noise"],
)
@pytest.mark.parametrize("delay_s", [0.0, 0.007, 0.035])
def test_linear_and_stepwise_paths_agree(extra, delay_s):
    scene = _with(make_scene(m=0.094, K=25.0, B=1.5, delay_s=delay_s), **extra)
    a = hapfid.simulate(scene, duration_s=10.0, seed=3)
    b = hapfid.simulate(scene, duration_s=10.0, seed=3, path="stepwise")
    assert a.info["simulator"]["path"] == "linear" and b.info["simulator"]["path"] == "stepwise"
    for col in ("position_m", "force_command_N"):
        x, y = a.column(col), b.column(col)
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-9 * np.max(np.abs(y)))
    np.testing.assert_array_equal(a.column("force_exogenous_N"), b.column("force_exogenous_N"))


@settings(max_examples=25, deadline=None)
@given(
    m=st.floats(0.01, 1.0),
    b=st.floats(0.0, 2.0),
    T=st.sampled_from([1e-4, 1e-3, 1e-2]),
)
def test_plant_transfer_is_the_zoh_equivalent(m, b, T):
    plant = Plant.from_device(m, b, T)
    num, den = plant.transfer()
    sys_d = signal.cont2discrete(([1.0], [m, b, 0.0]), T, method="zoh")
    w = np.array([0.3, 3.0, 0.5 * np.pi / T])
    _, h_ref = signal.freqz(np.ravel(sys_d[0]), sys_d[1], worN=w * T)
    _, h = signal.freqz(num, den, worN=w * T)
    np.testing.assert_allclose(h, h_ref, rtol=1e-6)


@pytest.mark.parametrize("name", ["sampling", "velocity_filter", "delay"])
def test_effect_coefficients_equal_their_z_factors(name):
    params = {"sampling": {}, "velocity_filter": {"cutoff_rad_s": 125.0},
              "delay": {"delay_s": 0.004}}[name]
    T = 1e-3
    effect = REGISTRY[name].from_params(params, T)
    z = np.exp(1j * np.geomspace(0.1, 3000, 50) * T)
    num, den = effect.coefficients(T)
    h = np.polyval(num[::-1], 1 / z) / np.polyval(den[::-1], 1 / z)
    factor = (effect.velocity_factor_z if effect.stage == "velocity" else effect.feedback_factor_z)
    np.testing.assert_allclose(h, factor(z, T), rtol=1e-12)


def test_loop_polynomials_match_closed_form():
    scene = make_scene(m=0.094, b=0.1, K=50.0, B=1.0, cutoff_rad_s=125.0, delay_s=0.003)
    T = scene.sample_period_s
    poly = LoopPolynomials(Plant.from_device(scene.m, scene.b, T), scene.K, scene.B,
                           _stages(scene))
    w = np.geomspace(0.1, 0.9 * np.pi / T, 200)
    _, x_over_f = signal.freqz(poly.num_f, poly.den, worN=w * T)
    Z = hapfid.closed_loop_impedance(scene, w, "hybrid", human_force="held")
    np.testing.assert_allclose(1.0 / (1j * w * x_over_f), Z, rtol=1e-7)


def test_saturation_clips_and_flags():
    scene = _with(make_scene(K=200.0, B=1.0), saturation={"max_force_N": 0.5})
    cap = hapfid.simulate(scene, duration_s=5.0, seed=1)
    u = cap.column("force_command_N")
    flags = cap.column("flags")
    assert np.max(np.abs(u)) <= 0.5
    clipped = (flags & FLAG_SATURATED) != 0
    assert clipped.any() and not clipped.all()
    np.testing.assert_allclose(np.abs(u[clipped]), 0.5)
    # Nonlinear: the sample-by-sample loop, in Python or compiled (test_simulate_fast.py).
    assert cap.info["simulator"]["path"] in ("stepwise", "compiled")


def test_quantization_reports_whole_counts():
    q = 2e-5
    scene = _with(make_scene(), quantization={"resolution_m": q})
    x = hapfid.simulate(scene, duration_s=2.0).column("position_m")
    np.testing.assert_allclose(x / q, np.round(x / q), atol=1e-9)
    assert np.unique(x).size > 10


def test_friction_sticks_below_breakaway_and_slides_above():
    scene = _with(make_scene(K=0.0, B=0.0, m=0.1, b=0.1, cutoff_rad_s=None),
                  friction={"coulomb_N": 0.2})
    n = 20000  # 20 time constants m / b
    stuck = hapfid.simulate(scene, force=np.full(n, 0.19)).column("position_m")
    assert np.all(stuck == 0.0)
    # Above breakaway the free mass-damper settles at (F - Fc) / b.
    x = hapfid.simulate(scene, force=np.full(n, 0.3)).column("position_m")
    v_end = (x[-1] - x[-2]) / scene.sample_period_s
    assert v_end == pytest.approx((0.3 - 0.2) / 0.1, rel=1e-3)


def test_friction_stops_a_sliding_mass_exactly():
    """From 1 m/s with no force the mass stops where the energy balance says, then stays."""
    m, fc = 0.1, 0.5
    ctx = SimContext(1e-3, 1, m, 0.0, np.random.default_rng(0))
    advance = REGISTRY["friction"].from_params({"coulomb_N": fc}, 1e-3).stepper(ctx)
    x, v = 0.0, 1.0
    for _ in range(1000):
        x, v = advance(x, v, 0.0)
    assert v == 0.0
    assert x == pytest.approx(m * 1.0**2 / (2 * fc), rel=1e-12)


@pytest.mark.parametrize("kind", ["white_noise", "chirp", "sine", "multisine"])
def test_excitation_amplitude_and_seeding(kind):
    spec = dict(hapfid.Scene.from_dict({"name": "e", "device": {"mass_kg": 0.1,
                "damping_Ns_per_m": 0.1}, "environment": {"type": "spring",
                "stiffness_N_per_m": 1.0}, "excitation": {"type": kind,
                "amplitude_N": 2.0}}).excitation)
    f1 = excitation_force(spec, 20000, 1e-3, np.random.default_rng(1))
    f2 = excitation_force(spec, 20000, 1e-3, np.random.default_rng(1))
    np.testing.assert_array_equal(f1, f2)
    if kind in ("white_noise", "multisine"):
        assert np.sqrt(np.mean(f1**2)) == pytest.approx(2.0, rel=1e-12)
    else:
        assert np.max(np.abs(f1)) == pytest.approx(2.0, rel=1e-3)
        assert abs(f1[0]) < 1e-9


def test_band_limited_white_noise_has_no_power_above_its_edge():
    spec = {"type": "white_noise", "amplitude_N": 1.0, "f_stop_hz": 25.0}
    f = excitation_force(spec, 2**15, 1e-3, np.random.default_rng(0), band_limited=True)
    freq, p = signal.welch(f, fs=1000.0, nperseg=1024)
    assert p[freq > 100].mean() < 1e-4 * p[freq < 20].mean()


def test_seed_changes_noise_but_not_the_scene():
    scene = make_scene()
    a = hapfid.simulate(scene, duration_s=1.0, seed=1).column("force_exogenous_N")
    b = hapfid.simulate(scene, duration_s=1.0, seed=2).column("force_exogenous_N")
    c = hapfid.simulate(scene, duration_s=1.0, seed=1).column("force_exogenous_N")
    assert not np.allclose(a, b)
    np.testing.assert_array_equal(a, c)


def test_refusals_name_the_fix():
    with pytest.raises(hapfid.SceneError, match="sampling"):
        hapfid.simulate(make_scene(sampling=False), duration_s=1.0)
    scene = _with(make_scene(), saturation={"max_force_N": 1.0})
    with pytest.raises(hapfid.SceneError, match="nonlinear effects"):
        hapfid.simulate(scene, duration_s=1.0, path="linear")
    with pytest.raises(hapfid.SceneError, match="quantization.resolution_m"):
        _with(make_scene(), quantization={"resolution_m": -1})


def test_a_simulated_run_is_the_same_bytes_whenever_it_is_made(tmp_path, monkeypatch):
    # no creation or start time in a simulation's record: the release's captures, and all
    # that is made from them, are byte-reproducible run to run (docs/provenance.md)
    from hapfid.capture.logs import read_capture, write_capture

    scene = make_scene()
    files = []
    for epoch in ("1000", "2000"):
        monkeypatch.setenv("SOURCE_DATE_EPOCH", epoch)
        files.append(write_capture(hapfid.simulate(scene, 0.2, seed=4),
                                   tmp_path / f"sim{epoch}.parquet"))
    assert files[0].read_bytes() == files[1].read_bytes()
    capture = read_capture(files[0], scene=scene)
    assert capture.info["start_time"] is None and "created" not in capture.metadata
