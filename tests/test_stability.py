"""Exact sampled-data stability against time-domain simulation and the continuous oracle."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from conftest import make_scene
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import hapfid
from hapfid.theory import _certified as _cert
from hapfid.theory import stability as stab
from hapfid.theory.passivity import colgate_condition

pytestmark = pytest.mark.dispatch  # verdicts under another CPU, too (decision 0145)


def _impulse_growth(scene: hapfid.Scene, n: int = 20000) -> float:
    """max |x| over the last tenth of an impulse response over max |x| of the first tenth."""
    force = np.zeros(n)
    force[0] = 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        x = hapfid.simulate(scene, force=force, path="linear").data["position_m"].to_numpy()
    if not np.all(np.isfinite(x)):
        return math.inf
    head = np.abs(x[: n // 10]).max()
    return float(np.abs(x[-n // 10:]).max() / head)


def _quiet(**kw) -> hapfid.Scene:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return make_scene(**kw)


@pytest.mark.parametrize(
    "kw",
    [
        # the oracle passes both, the sampled loop diverges (discrete damping B T / m)
        {"m": 1e-4, "K": 50.0, "B": 1.0, "cutoff_rad_s": None},
        {"K": 1e6, "B": 600.0, "cutoff_rad_s": None},
    ],
)
def test_oracle_passes_but_exact_loop_and_simulation_diverge(kw):
    scene = _quiet(**kw)
    assert stab.continuous_oracle(scene).stable
    assert stab.max_pole_modulus(scene) > 1.0
    assert not stab.is_stable(scene)
    assert _impulse_growth(scene) > 1e3


def test_the_issue_scene_diverges_in_simulation_as_the_poles_say():
    # m = 1e-4 kg, K = 50, B = 1: 30 000 samples of white noise (the issue's count)
    scene = _quiet(m=1e-4, K=50.0, B=1.0, cutoff_rad_s=None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        x = hapfid.simulate(scene, 30.0).data["position_m"].to_numpy()
    assert (~np.isfinite(x)).sum() > 0


def test_delay_margin_is_the_boundary_in_simulation():
    scene = hapfid.load_scene("config/scenes/fig07_spring_damper_delay.yaml")
    T = scene.sample_period_s
    td = stab.largest_delay_s(scene)
    k = round(td / T)
    inside = scene.with_values({"effects.delay.delay_s": k * T})
    outside = scene.with_values({"effects.delay.delay_s": (k + 1) * T})
    assert stab.is_stable(inside) and not stab.is_stable(outside)
    # k is below the oracle's bound: the filter's lag costs damping the oracle does not see
    assert td < (scene.b + scene.B) / scene.K - T / 2
    assert _impulse_growth(inside, 40000) < 1.0
    assert _impulse_growth(outside, 40000) > 1.0


def test_sample_period_margin_is_the_boundary_in_simulation():
    scene = _quiet(K=200.0, B=0.5, cutoff_rad_s=None, delay_s=None)
    Tmax = stab.longest_sample_period_s(scene)
    below = _quiet(K=200.0, B=0.5, cutoff_rad_s=None, delay_s=None, T=Tmax * 0.97)
    above = _quiet(K=200.0, B=0.5, cutoff_rad_s=None, delay_s=None, T=Tmax * 1.03)
    assert stab.max_pole_modulus(below) < 1.0 < stab.max_pole_modulus(above)
    assert _impulse_growth(below, 40000) < 1.0 and _impulse_growth(above, 40000) > 1.0


def test_lowest_cutoff_is_the_boundary():
    scene = _quiet(K=300.0, B=1.0, cutoff_rad_s=1000.0, delay_s=0.002)
    w = stab.lowest_cutoff_rad_s(scene)
    assert w is not None and 0 < w < 1000.0
    lower = _quiet(K=300.0, B=1.0, cutoff_rad_s=w * 0.97, delay_s=0.002)
    upper = _quiet(K=300.0, B=1.0, cutoff_rad_s=w * 1.03, delay_s=0.002)
    assert not stab.is_stable(lower) and stab.is_stable(upper)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(
    m=st.floats(1e-4, 1.0),
    b=st.floats(0.0, 1.0),
    K=st.floats(1.0, 1e5),
    B=st.floats(0.0, 50.0),
    T=st.sampled_from([1e-4, 5e-4, 1e-3]),
    k=st.integers(0, 6),
    cutoff=st.one_of(st.none(), st.floats(10.0, 1e4)),
)
def test_exact_verdict_agrees_with_simulation(m, b, K, B, T, k, cutoff):
    scene = _quiet(m=m, b=b, K=K, B=B, T=T, delay_s=k * T, cutoff_rad_s=cutoff)
    rho = stab.max_pole_modulus(scene)
    assume(abs(rho - 1.0) > 2e-3)  # clearly on one side (growth visible in 20 000 samples)
    growth = _impulse_growth(scene)
    if rho < 1.0:
        assert growth < 1e-3
    else:
        assert growth > 1e3


def test_poles_are_the_simulators_loop_poles():
    scene = _quiet(K=80.0, B=0.7, cutoff_rad_s=200.0, delay_s=0.003)
    from hapfid.effects import by_stage
    from hapfid.simulation.linear import LoopPolynomials
    from hapfid.simulation.plant import Plant

    poly = LoopPolynomials(Plant.from_device(scene.m, scene.b, scene.sample_period_s),
                           scene.K, scene.B, by_stage(scene.effects))
    peer = np.roots(poly.den)  # independent root finder on the same polynomial
    ours = stab.closed_loop_poles(scene)
    assert np.abs(peer).max() == pytest.approx(np.abs(ours).max(), rel=1e-9)
    assert sorted(np.abs(peer)) == pytest.approx(sorted(np.abs(ours)), abs=1e-9)


def test_damper_drift_mode_is_divided_out():
    scene = _quiet(env="damper", B=1.0, cutoff_rad_s=125.0)
    from hapfid.effects import by_stage
    from hapfid.simulation.linear import LoopPolynomials
    from hapfid.simulation.plant import Plant

    poly = LoopPolynomials(Plant.from_device(scene.m, scene.b, scene.sample_period_s),
                           0.0, scene.B, by_stage(scene.effects))
    assert np.min(np.abs(np.roots(poly.den) - 1.0)) < 1e-6  # the free position's integrator
    assert stab.max_pole_modulus(scene) < 1.0
    assert np.min(np.abs(stab.closed_loop_poles(scene) - 1.0)) > 1e-3


def test_grid_is_vectorized_and_equal_to_scene_by_scene():
    scene = _quiet()
    K = np.geomspace(1.0, 5e4, 100)
    B = np.linspace(0.0, 20.0, 100)
    rho = stab.max_pole_modulus(scene, K[:, None], B[None, :])
    assert rho.shape == (100, 100)
    for i, j in [(0, 0), (37, 81), (99, 99), (60, 5)]:
        one = _quiet(K=float(K[i]), B=float(B[j]))
        assert rho[i, j] == pytest.approx(stab.max_pole_modulus(one), rel=1e-9)


def test_exact_boundary_tends_to_the_oracle_as_T_goes_to_zero():
    # No filter: K* (T/2) = b + B is the oracle; the exact boundary approaches it as T -> 0.
    def boundary(T: float) -> float:
        scene = _quiet(K=1.0, B=1.0, T=T, cutoff_rad_s=None, delay_s=None)
        lo, hi = 0.5 * 2.2 / T, 2.0 * 2.2 / T
        for _ in range(60):
            mid = math.sqrt(lo * hi)
            lo, hi = (mid, hi) if stab.is_stable(scene, mid, 1.0) else (lo, mid)
        return lo / ((scene.b + scene.B) / (T / 2))

    ratios = [boundary(T) for T in (1e-3, 1e-4, 1e-5)]
    errors = [abs(r - 1.0) for r in ratios]
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 2e-3


def test_report_keys_and_colgate():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = hapfid.load_scene("examples/my_display.yaml")
    report = stab.stability_report(scene)
    d = report.to_dict()
    assert isinstance(d["stable"], bool) and isinstance(d["max_pole_modulus"], float)
    assert d["stable"] is False and d["max_pole_modulus"] > 1.0
    assert d["oracle"]["margin_Ns_per_m"] == pytest.approx(-0.175)
    assert d["passivity"]["energy_generating_bands_rad_s"]
    c = colgate_condition(scene)
    assert c["b_Ns_per_m"] == 0.2 and c["rhs_Ns_per_m"] == pytest.approx(300 * 5e-4 / 2)
    # the largest delay found is stable and one more sample is not
    td = report.largest_delay_s
    assert td is not None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert stab.is_stable(scene.with_values({"effects.delay.delay_s": td}))
        assert not stab.is_stable(scene.with_values({"effects.delay.delay_s": td + 5e-4}))


def test_unsampled_scene_is_refused_with_the_fix():
    scene = _quiet(sampling=False, delay_s=None)
    with pytest.raises(hapfid.SceneError, match="sampling"):
        stab.max_pole_modulus(scene)
    assert stab.stability_report(scene).basis.startswith("continuous oracle")


def test_delay_margin_grid_equals_scene_by_scene():
    scene = hapfid.load_scene("config/scenes/fig07_spring_damper_delay.yaml")
    K = np.geomspace(20.0, 2000.0, 12)
    B = np.linspace(0.0, 5.0, 9)
    grid = stab.largest_delay_s(scene, stiffness_N_per_m=K[:, None], damping_Ns_per_m=B[None, :])
    assert grid.shape == (12, 9)
    for i, j in [(0, 0), (3, 8), (11, 4), (7, 1), (5, 5)]:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            one = scene.with_values({"environment.stiffness_N_per_m": float(K[i]),
                                     "environment.damping_Ns_per_m": float(B[j])})
        expected = stab.largest_delay_s(one)
        assert (np.isnan(grid[i, j]) and expected is None) or grid[i, j] == expected


@settings(max_examples=40, deadline=None)
@given(
    m=st.floats(1e-4, 1.0),
    K=st.floats(0.0, 1e5),
    B=st.floats(0.0, 100.0),
    k=st.integers(0, 30),
    cutoff=st.one_of(st.none(), st.floats(5.0, 1e4)),
)
def test_schur_cohn_verdict_equals_the_eigenvalue_verdict(m, K, B, k, cutoff):
    # the margin searches' batch (Schur-Cohn with its bound) and the single verdict (roots
    # with theirs) agree everywhere, near the circle too (extended precision decides there)
    scene = _quiet(m=m, K=max(K, 1.0), B=B, delay_s=k * 1e-3, cutoff_rad_s=cutoff)
    batch = stab._stable_batch([stab._Loop(scene)], scene.K, scene.B)[0]
    assert _cert.NAMES[int(batch)] == stab.stability_verdict(scene)


def test_schur_cohn_holds_for_long_delays():
    # degree up to ~200: the step-down keeps the eigenvalue verdict
    scene = _quiet(env="damper", B=1.0, cutoff_rad_s=125.0)
    for k in range(0, 201, 25):
        loops = [stab._Loop(scene, delay_samples=k)]
        for B in (0.3, 1.0, 3.0):
            rho = stab.max_pole_modulus(scene.with_values({"effects.delay.delay_s": k * 1e-3}),
                                        0.0, B)
            assert (stab._stable_batch(loops, 0.0, B)[0] == _cert.STABLE) == (rho < 1.0)


def test_damper_delay_margin_is_its_boundary():
    scene = hapfid.load_scene("config/scenes/fig04b_damper_delay.yaml")
    report = stab.stability_report(scene)
    td, T = report.largest_delay_s, scene.sample_period_s
    assert not report.largest_delay_capped and 0.1 < td < 0.3
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        inside = scene.with_values({"effects.delay.delay_s": td})
        outside = scene.with_values({"effects.delay.delay_s": td + T})
    assert stab.is_stable(inside) and not stab.is_stable(outside)
