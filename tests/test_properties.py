"""Hypothesis properties of the impedance models and effective impedances."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import make_scene
from hypothesis import given, settings
from hypothesis import strategies as st

import hapfid
from hapfid.theory import impedance_function

# Random scenes may lie beyond the stability boundary; the models are still defined there.
pytestmark = pytest.mark.filterwarnings("ignore::hapfid.StabilityWarning")

positive = st.floats(min_value=1e-3, max_value=1e3, allow_nan=False)
scenes = st.builds(
    lambda m, b, K, B, w0, k: make_scene(m=m, b=b, K=K, B=B, cutoff_rad_s=w0, delay_s=k * 1e-3),
    m=st.floats(0.01, 2.0), b=st.floats(0.0, 2.0), K=st.floats(0.0, 1000.0),
    B=st.floats(0.0, 5.0), w0=st.floats(0.5, 5000.0), k=st.integers(0, 30),
)


@settings(max_examples=60, deadline=None)
@given(scene=scenes, w=st.lists(positive, min_size=1, max_size=20),
       model=st.sampled_from(["continuous", "hybrid"]))
def test_conjugate_symmetry(scene, w, model):
    w = np.array(w)
    np.testing.assert_allclose(hapfid.closed_loop_impedance(scene, -w, model),
                               np.conj(hapfid.closed_loop_impedance(scene, w, model)),
                               rtol=1e-12)


@settings(max_examples=60, deadline=None)
@given(m=st.floats(0.01, 2.0), b=st.floats(0.0, 2.0), K=st.floats(0.0, 1e4),
       B=st.floats(0.0, 10.0), w=st.lists(positive, min_size=1, max_size=20))
def test_no_effect_scene_is_ideal(m, b, K, B, w):
    scene = make_scene(m=m, b=b, K=K, B=B, cutoff_rad_s=None, delay_s=None, sampling=False)
    s = 1j * np.array(w)
    np.testing.assert_allclose(hapfid.closed_loop_impedance(scene, np.array(w)),
                               m * s + b + K / s + B, rtol=1e-13)


@settings(max_examples=40, deadline=None)
@given(scene=scenes)
def test_effective_impedances_finite_and_switch_only_at_quadrant_boundaries(scene):
    w = np.geomspace(0.1, 1000.0, 400)
    f = impedance_function(scene)
    eff = hapfid.effective_impedances(f(w), w, evaluate=f)
    for values in eff.values.values():
        assert np.all(np.isfinite(values))
    quadrant = np.floor(eff.phase_deg / 90.0)
    for name in ("ES", "ED", "EM", "EIF", "EJF"):
        switches = np.flatnonzero(np.diff(eff.applies(name).astype(int)))
        # applicability changes only where the phase crosses a multiple of 90 deg
        assert np.all(quadrant[switches] != quadrant[switches + 1])


@settings(max_examples=30, deadline=None)
@given(scene=scenes, frac=st.floats(0.001, 0.01))
def test_hybrid_tends_to_continuous_below_nyquist(scene, frac):
    # Shrinking T by 100x at a fixed physical frequency brings the hybrid model to the continuous.
    coarse = scene
    fine = scene.with_values({"render.sample_period_s": scene.sample_period_s / 100,
                              "effects.delay.delay_s": scene.delay_s})
    w = np.array([frac * np.pi / coarse.sample_period_s])
    err = []
    for sc in (coarse, fine):
        Zc = hapfid.closed_loop_impedance(sc, w)
        Zh = hapfid.closed_loop_impedance(sc, w, "hybrid")
        err.append(abs(Zh[0] / Zc[0] - 1))
    assert err[1] <= max(err[0] / 10, 1e-9)
