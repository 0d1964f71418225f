"""The certified Newton MBK fit (hapfid.characterize.fast) against the cvxpy reference."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from conftest import make_scene
from hypothesis import given, settings
from hypothesis import strategies as st

import hapfid
from hapfid.characterize import (
    SolverFallbackWarning,
    ade,
    characterization_grid,
    fast,
    fit_mbk,
    mbk_impedance,
)
from hapfid.characterize.fast import SOLVER_NAME, fit_mbk_batch, solve_batch

N = 1000
# A display whose optimal model has B at its bound warns so (fit_warnings); not the point here.
pytestmark = pytest.mark.filterwarnings("ignore::hapfid.exceptions.CharacterizationWarning")


def term_scales(Z, w, band):
    """The size of each term on the band (N s/m per kg, N s/m, N s/m per N/m): mean |Z|/w,
    |Z|, |Z| w -- the unit of '1e-8 absolute' for a parameter at (or near) its bound."""
    inside = (w >= band[0]) & (w <= band[1])
    mag, wi = np.abs(Z[inside]), w[inside]
    return np.array([np.mean(mag / wi), np.mean(mag), np.mean(mag * wi)])


def assert_agree(new, ref, Z, w, band, weight="linear"):
    """Parameters to 1e-5 relative, or 1e-8 of the term's scale for a term at its bound.

    Where cvxpy itself is off by more (measured: K by 6e-5 on a flat optimum, K=1 N/m with
    B=3 N s/m under the log weight), an independent peer decides: Nelder-Mead on the ADE from
    cvxpy's point must land on the Newton fit, and the Newton fit's ADE must be the lower.
    """
    got, want = np.asarray(new.params), np.asarray(ref.params)
    tol = 1e-5 * np.abs(want) + 1e-8 * term_scales(Z, w, band)
    if not np.all(np.abs(got - want) <= tol):
        from scipy.optimize import minimize

        def objective(q):
            return ade(mbk_impedance(*(np.abs(q) * want), w), Z, w, weight, band)

        peer = minimize(objective, np.ones(3), method="Nelder-Mead",
                        options={"xatol": 1e-12, "fatol": 1e-18, "maxiter": 4000})
        polished = np.abs(peer.x) * want
        assert new.ade <= ref.ade
        assert np.all(np.abs(got - polished) <= tol), (got, want, polished)
    # The certified fit is never worse than cvxpy's (measured: cvxpy 3.6e-6 worse on
    # K1e5_m10g per decade, its own dual bound not certifying it), and cvxpy's ADE is never
    # below the Newton fit's certified lower bound (weak duality).
    assert new.ade <= ref.ade * (1 + 1e-9) + 1e-15
    assert new.ade == pytest.approx(ref.ade, rel=1e-5)
    assert ref.ade >= new.ade_lower_bound * (1 - 1e-12)


def reference(Z, w, weight="linear", band=None, **kwargs):
    """The cvxpy fit (its own tolerance fallbacks are part of the reference, not a failure)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SolverFallbackWarning)
        warnings.filterwarnings("ignore", "Solution may be inaccurate", UserWarning)
        return fit_mbk(Z, w, weight, band, method="cvxpy", **kwargs)


HARD = [
    ({"K": 1e5, "m": 0.01, "B": 50.0, "cutoff_rad_s": 5000.0}, (0.1, 1000.0)),
    ({"K": 1e6, "m": 1e-4, "B": 10.0}, (0.1, 1e4)),
    ({"K": 25.0, "B": 1.5, "cutoff_rad_s": 2 * np.pi * 0.1}, (0.1, 1000.0)),
    ({"K": 25.0, "B": 1.5, "delay_s": 0.05}, (0.1, 1000.0)),
    ({"K": 50.0, "B": 1.0}, (1e-3, 1e5)),
    ({"K": 100.0, "B": 0.0, "b": 0.050000001, "delay_s": 0.0, "sampling": True}, (0.1, 1000.0)),
    ({"K": 1e6, "m": 1e-4, "b": 0.1}, (1e-3, 1e7)),
]
HARD_IDS = ["K1e5_m10g", "K1e6_m0.1g", "cutoff_0p1hz", "delay_50ms", "band_1e-3_1e5",
            "near_zero_at_resonance", "K1e6_m0.1g_band_1e-3_1e7"]


def hard_impedance(kwargs, band):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", hapfid.StabilityWarning)
        scene = make_scene(**{"cutoff_rad_s": None} | kwargs)
    w = characterization_grid(band, N)
    return hapfid.closed_loop_impedance(scene, w), w


@pytest.mark.dispatch
@pytest.mark.parametrize("weight", ["linear", "log", "per_decade"])
@pytest.mark.parametrize(("kwargs", "band"), HARD, ids=HARD_IDS)
def test_hard_cases_are_certified_and_agree_with_cvxpy(kwargs, band, weight):
    # Every hard case certifies, on either path and CPU dispatch (the README's test command
    # reruns this under another one): the tolerance sits above the iterate's floor near a
    # zero optimum (decision 0144), so no case is left to last-ulp rounding.
    Z, w = hard_impedance(kwargs, band)
    new = fit_mbk(Z, w, weight, band)
    ref = reference(Z, w, weight, band)
    assert new.solver == SOLVER_NAME and new.status == "optimal"
    F = _zero_model_ade(w, weight, band)
    assert new.ade - new.ade_lower_bound <= fast.GAP_RTOL * new.ade + fast.GAP_ATOL * F
    assert new.ade == pytest.approx(ade(new.impedance(w), Z, w, weight, band), rel=1e-12)
    assert_agree(new, ref, Z, w, band, weight)


def _zero_model_ade(w, weight, band):
    return ade(np.zeros_like(w, dtype=complex), np.ones_like(w, dtype=complex), w, weight, band)


@pytest.mark.parametrize("weight", ["linear", "per_decade"])
@pytest.mark.parametrize(
    ("M", "B", "K", "band"),
    [(1e-4, 0.1, 1e6, (1e-3, 1e7)), (0.1, 1e-9, 100.0, (0.1, 1000.0)),
     (0.01, 0.0, 1e5, (0.1, 100.0)), (1e-2, 0.0, 0.0, (1.0, 1e4))],
    ids=["K1e6_ten_decades", "near_zero_resonance", "undamped_stiff", "pure_mass"],
)
def test_exact_mbk_impedances_are_recovered(M, B, K, band, weight):
    w = characterization_grid(band, N)
    Z = mbk_impedance(M, B, K, w)
    new = fit_mbk(Z, w, weight, band)
    assert new.solver == SOLVER_NAME
    tol = 1e-8 * term_scales(Z, w, band) + 1e-9 * np.abs([M, B, K])
    assert np.all(np.abs(np.subtract(new.params, (M, B, K))) <= tol)
    assert new.ade < 1e-9


@given(
    K=st.floats(1.0, 1e6), B=st.floats(0.0, 50.0), b=st.floats(0.0, 1.0),
    delay_ms=st.integers(0, 50), cutoff=st.one_of(st.none(), st.floats(0.6, 1e4)),
    weight=st.sampled_from(["linear", "log", "per_decade"]),
)
@settings(max_examples=12, deadline=None)
def test_random_displays_agree_with_cvxpy(K, B, b, delay_ms, cutoff, weight):
    band = (0.1, 1000.0)
    Z, w = hard_impedance({"K": K, "B": B, "b": b, "delay_s": delay_ms * 1e-3,
                           "cutoff_rad_s": cutoff}, band)
    new = fit_mbk(Z, w, weight, band)
    if new.solver != SOLVER_NAME:  # not certified: the fallback is the reference itself
        assert new.attempts[0][0].startswith(SOLVER_NAME)
        return
    assert_agree(new, reference(Z, w, weight, band), Z, w, band, weight)


@pytest.mark.dispatch
@pytest.mark.parametrize("terms", ["BK", "MB", "B"])
def test_restricted_models_agree_with_cvxpy(terms):
    Z, w = hard_impedance({"K": 300.0, "B": 2.0, "delay_s": 0.01, "cutoff_rad_s": 300.0},
                          (0.1, 1000.0))
    new = fit_mbk(Z, w, terms=terms)
    ref = reference(Z, w, terms=terms)
    assert new.solver == SOLVER_NAME and new.terms == terms
    for i, t in enumerate("MBK"):
        if t not in terms:
            assert new.params[i] == 0.0
    assert_agree(new, ref, Z, w, (w[0], w[-1]))


@pytest.mark.dispatch
def test_batch_equals_one_fit_per_scene():
    w = characterization_grid((0.1, 1000.0), 400)
    Zs = np.array([hapfid.closed_loop_impedance(
        make_scene(K=K, B=1.0, delay_s=td, cutoff_rad_s=200.0), w)
        for K, td in [(50.0, 0.0), (100.0, 0.005), (20.0, 0.02), (10.0, 0.01)]])
    batch = solve_batch(Zs, w, "log")
    assert batch.certified.all()
    for s, Z in enumerate(Zs):
        one = fit_mbk(Z, w, "log")
        np.testing.assert_allclose(batch.params[s], one.params, rtol=1e-9, atol=1e-14)
        assert batch.ade[s] == pytest.approx(one.ade, rel=1e-12)
    fits = fit_mbk_batch(Zs, w, "log")
    assert [f.solver for f in fits] == [SOLVER_NAME] * len(Zs)
    np.testing.assert_allclose([f.params for f in fits], batch.params, rtol=0, atol=0)


def test_an_uncertified_fit_falls_back_to_cvxpy_and_says_so(monkeypatch):
    Z, w = hard_impedance({"K": 300.0, "B": 2.0, "cutoff_rad_s": 300.0}, (0.1, 1000.0))

    def no_newton(data, upper):  # the start point only: its gap cannot certify it
        x = fast._least_squares_start(data, upper)
        nan = np.full(len(x), np.nan)  # no certificate yet: solve_batch computes it
        return x, np.zeros(len(x), dtype=int), np.full(len(x), 1e-3), nan, nan.copy()

    monkeypatch.setattr(fast, "_newton", no_newton)
    monkeypatch.setattr(fast, "_USE_COMPILED", False)
    with warnings.catch_warnings():
        warnings.simplefilter("error", SolverFallbackWarning)  # normal (decision 0144)
        fit = fit_mbk(Z, w)
    assert fit.solver == "CLARABEL"
    assert fit.attempts[0][0].startswith(SOLVER_NAME) and "uncertified" in fit.attempts[0][1]
    monkeypatch.undo()
    assert_agree(fit_mbk(Z, w), fit, Z, w, (w[0], w[-1]))


def test_the_gap_is_a_true_bound_on_a_suboptimal_point():
    # The certificate of a point that is not optimal must exceed its true suboptimality.
    Z, w = hard_impedance({"K": 300.0, "B": 2.0, "delay_s": 0.01}, (0.1, 1000.0))
    best = reference(Z, w)
    _, band, p, upper = fast._prepare(w, "linear", None, "trapezoid", "MBK")
    data = fast._Data(Z[None], w, p)
    x_opt = np.asarray(best.params) / data.scale[0]
    for factor in (1.0 + 1e-3, 0.9, 1.5):
        x = (x_opt * factor)[None]
        for delta in (1e-3, 1e-8):
            f, gap = fast._gap(data, x, upper, delta * data.m)
            assert f[0] - gap[0] <= best.ade * (1 + 1e-9)  # a lower bound on the optimum
            assert gap[0] >= f[0] - best.ade - 1e-12


def test_cvxpy_is_used_when_configured():
    Z, w = hard_impedance({"K": 300.0, "B": 2.0}, (0.1, 1000.0))
    assert reference(Z, w).solver == "CLARABEL"
    assert fit_mbk(Z, w, tol=1e-8).solver == "CLARABEL"
    assert fit_mbk(Z, w, method="newton").solver == SOLVER_NAME
    with pytest.raises(hapfid.HapfidError, match="method"):
        fit_mbk(Z, w, method="simplex")


@pytest.mark.dispatch
@pytest.mark.parametrize("weight", ["linear", "per_decade"])
def test_numpy_and_compiled_iterations_agree(weight, monkeypatch):
    # Without numba the numpy iteration and longdouble certificate run (CI may not install
    # the 'fast' extra); with it, the compiled fit and double-double certificate: both reach
    # the same certified fits on the hard cases.
    pytest.importorskip("numba")
    rows = [hard_impedance(kwargs, band) for kwargs, band in HARD if band == (0.1, 1000.0)]
    w = rows[0][1]
    Zs = np.array([Z for Z, _ in rows])
    compiled = solve_batch(Zs, w, weight)
    monkeypatch.setattr(fast, "_USE_COMPILED", False)
    plain = solve_batch(Zs, w, weight)
    assert compiled.certified.sum() == plain.certified.sum() >= len(Zs) - 1
    both = compiled.certified & plain.certified
    scale = np.array([term_scales(Z, w, (w[0], w[-1])) for Z in Zs])
    np.testing.assert_array_less(np.abs(compiled.params - plain.params)[both],
                                 (1e-7 * np.abs(plain.params) + 1e-9 * scale)[both] + 1e-300)


def test_without_numba_the_numpy_path_certifies_and_agrees(monkeypatch):
    # numba missing (kernels() found nothing): the numpy iteration and the longdouble
    # certificate alone, held to the same agreement with cvxpy on two hard cases.
    from hapfid.characterize import _newton_kernel

    monkeypatch.setattr(_newton_kernel, "_ok", [False])
    assert fast._kernels() is None
    for kwargs, band in (HARD[0], HARD[3]):
        Z, w = hard_impedance(kwargs, band)
        new = fit_mbk(Z, w, "linear", band)
        assert new.solver == SOLVER_NAME
        assert_agree(new, reference(Z, w, "linear", band), Z, w, band)


def test_without_an_extended_longdouble_the_numpy_certificate_refuses(monkeypatch):
    # Where np.longdouble is plain double (Windows, macOS arm64) the numpy certificate would
    # be float64-only, the kind that was once fooled: it certifies nothing and every fit
    # goes to cvxpy, recorded in its attempts.
    monkeypatch.setattr(fast, "_USE_COMPILED", False)
    monkeypatch.setattr(fast, "_EXTENDED", False)
    Z, w = hard_impedance({"K": 300.0, "B": 2.0, "cutoff_rad_s": 300.0}, (0.1, 1000.0))
    assert not solve_batch(Z, w).certified.any()
    with warnings.catch_warnings():
        warnings.simplefilter("error", SolverFallbackWarning)
        fit = fit_mbk(Z, w)
    assert fit.solver == "CLARABEL"
