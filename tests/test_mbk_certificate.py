"""Item 11: the cvxpy MBK fit recovers an exact MBK over many decades, and its ADE is certified."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hapfid.characterize.distortion import ade
from hapfid.characterize.mbk import fit_mbk, mbk_impedance
from hapfid.characterize.quadrature import characterization_grid
from hapfid.exceptions import CharacterizationError

pytestmark = pytest.mark.dispatch  # the certificate under another CPU, too


@pytest.mark.parametrize(
    ("M", "B", "K", "band"),
    [
        (1e-4, 0.1, 1e6, (1e-3, 1e7)),  # was B off by 99 % with ADE <= 7e-9 reported
        (1.0, 1e-6, 1.0, (1e3, 1e6)),  # was B off by 730 % after a solver fallback
    ],
)
@pytest.mark.parametrize("n", [200, 2000])
def test_per_decade_fit_recovers_an_exact_mbk(M, B, K, band, n):
    w = characterization_grid(band, n, "log")
    fit = fit_mbk(mbk_impedance(M, B, K, w), w, "per_decade", band)
    np.testing.assert_allclose(fit.params, (M, B, K), rtol=1e-6)
    zero_model = ade(np.zeros_like(w) + 0j, mbk_impedance(M, B, K, w), w, "per_decade", band)
    assert 0.0 <= fit.ade_lower_bound <= fit.ade <= 1e-9 * zero_model


def _display(w, delay_s, cutoff):
    s = 1j * w
    return 0.1 * s + 0.1 + (50.0 + 1.0 * s) * np.exp(-s * delay_s) / (1 + s / cutoff) / s


@settings(max_examples=15, deadline=None)
@given(delay_s=st.floats(0.0, 0.01), cutoff=st.floats(50.0, 2000.0),
       weight=st.sampled_from(["linear", "log", "per_decade"]),
       trial=st.tuples(st.floats(0, 1), st.floats(0, 5), st.floats(0, 200)))
def test_the_lower_bound_is_below_every_model(delay_s, cutoff, weight, trial):
    """Weak duality, checked against models the fit never saw (an independent peer)."""
    band = (1.0, 1000.0)
    w = characterization_grid(band, 300, "log")
    Z = _display(w, delay_s, cutoff)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit = fit_mbk(Z, w, weight, band)
    assert fit.ade_lower_bound <= fit.ade * (1 + 1e-9)
    other = ade(mbk_impedance(*trial, w), Z, w, weight, band)
    assert fit.ade_lower_bound <= other * (1 + 1e-9) + 1e-15
    assert fit.ade <= other * (1 + 1e-6) + 1e-12  # the fit beats any trial model


def test_ade_refuses_a_band_where_the_weight_is_zero():
    w = np.linspace(0.1, 0.9, 5)
    with pytest.raises(CharacterizationError, match="zero on the whole band"):
        ade(np.ones(5) + 0j, 2 * np.ones(5) + 0j, w, "log", (0.1, 0.9))


# --- the fast fit's compiled double-double certificate (decision 0120) -------------------------
# Checked against exact rational arithmetic (fractions.Fraction) and against the numpy
# extended-precision certificate it replaced (fast._gap): the error-free transformations are
# exact, the compensated sums stay inside the error bound the certificate charges, and on
# random and adversarial problems the dual point it builds is inside its balls exactly and its
# lower bound is below the exact dual value (so below the optimum, by weak duality).

from fractions import Fraction  # noqa: E402

from hapfid.characterize import _newton_kernel as kernel  # noqa: E402
from hapfid.characterize import fast  # noqa: E402

U = 2.0 ** -53
# magnitudes far from overflow and underflow (the certificate's data are; the products' error
# terms must stay normal numbers for TwoProduct to be exact)
moderate = st.one_of(st.just(0.0), st.floats(1e-120, 1e120), st.floats(-1e120, -1e-120))
_sized = st.one_of(st.just(0.0), st.floats(1e-8, 1e8), st.floats(-1e8, -1e-8))


def _implementations():
    """The Python sources, and the compiled functions when numba is installed."""
    out = [("python", kernel._PYTHON)]
    compiled = kernel.kernels()
    if compiled is not None:
        out.append(("compiled", compiled))
    return out


def _compiled():
    compiled = kernel.kernels()
    if compiled is None:
        pytest.skip("numba is not installed (the numpy fallback keeps fast._gap)")
    return compiled


@settings(max_examples=200, deadline=None)
@given(a=moderate, b=moderate)
def test_error_free_transformations_are_exact(a, b):
    for _, fn in _implementations():
        s, e = fn["_two_sum"](a, b)
        assert Fraction(s) + Fraction(e) == Fraction(a) + Fraction(b)
        assert s == a + b
        p, e = fn["_two_prod"](a, b)
        assert Fraction(p) + Fraction(e) == Fraction(a) * Fraction(b)
        assert p == a * b


@settings(max_examples=200, deadline=None)
@given(ah=moderate, lo=st.floats(-1, 1), b=moderate)
def test_double_double_steps_are_accurate(ah, lo, b):
    al = lo * U * abs(ah)  # a normalized double-double (|lo| <= u |hi|)
    exact_a = Fraction(ah) + Fraction(al)
    for _, fn in _implementations():
        h, low = fn["_dd_add_d"](ah, al, b)
        assert abs(Fraction(h) + Fraction(low) - (exact_a + Fraction(b))) \
            <= Fraction(2.0 ** -104) * (abs(exact_a) + abs(Fraction(b)))
        h, low = fn["_dd_mul_d"](ah, al, b)
        assert abs(Fraction(h) + Fraction(low) - exact_a * Fraction(b)) \
            <= Fraction(2.0 ** -104) * abs(exact_a * Fraction(b))


@settings(max_examples=60, deadline=None)
@given(terms=st.lists(st.tuples(_sized, _sized), min_size=1, max_size=60),
       cancel=st.booleans())
def test_double_double_sums_stay_inside_the_charged_bound(terms, cancel):
    # Products summed as the certificate sums D(v) and g (exact TwoProduct, renormalized
    # double-double accumulation); with cancel, every product is followed by its negative
    # plus a rounding-level rest. The charge: 2^-103 of the partial sums' magnitudes plus
    # 2^-104 of the terms' (decision 0120; the certificate charges the terms 2^-100).
    pairs = list(terms)
    if cancel:
        pairs = [q for a, b in terms for q in ((a, b), (-a, b * (1 + 1e-15)))]
    for _, fn in _implementations():
        hi = lo = partial = mag = 0.0
        exact = Fraction(0)
        for a, b in pairs:
            p, e = fn["_two_prod"](a, b)
            hi, lo, partial = fn["_acc_dd"](hi, lo, partial, p, e)
            exact += Fraction(a) * Fraction(b)
            mag += abs(a * b)
        bound = 2.0 ** -103 * partial + 2.0 ** -104 * mag * 1.01
        assert abs(Fraction(hi) + Fraction(lo) - exact) <= Fraction(bound)


def _rows(Z, w, weight, band):
    _, _, p, upper = fast._prepare(w, weight, band, "trapezoid", "MBK")
    data = fast._Data(Z[None], w, p)
    rows = [np.ascontiguousarray(a[0], dtype=float) for a in
            (data.a_M, data.a_B, data.a_K, data.y_re, data.y_im, data.c, data.m)]
    return data, rows, float(data.F[0])


def _exact_check(rows, F, x, up, box, work, lower):
    """The dual point in ``work`` checked in exact arithmetic; returns ``D(v)`` (a Fraction)."""
    aM, aB, aK, yr, yi, c, _ = ([Fraction(float(v)) for v in a] for a in rows)
    n = len(aM)
    v_re = [Fraction(work[4, i]) + Fraction(work[5, i]) for i in range(n)]
    v_im = [Fraction(work[6, i]) + Fraction(work[7, i]) for i in range(n)]
    for i in range(n):  # every ||v_i|| <= c_i, exactly
        assert v_re[i] ** 2 + v_im[i] ** 2 <= c[i] ** 2, i
    g = [sum(v_im[i] * aM[i] for i in range(n)), sum(v_re[i] * aB[i] for i in range(n)),
         -sum(v_im[i] * aK[i] for i in range(n))]
    dual = -sum(v_re[i] * yr[i] + v_im[i] * yi[i] for i in range(n))
    for j in range(3):
        if up[j] > 0 and g[j] < 0:
            dual += Fraction(float(box[j])) * g[j]
    assert Fraction(lower) <= dual  # the rounding bound covers the rounding
    return dual


def _objective(rows, x):
    aM, aB, aK, yr, yi, c, _ = rows
    return float(np.sum(c * np.hypot(aB * x[1] - yr, aM * x[0] - aK * x[2] - yi)))


def _certify_exactly(compiled, rows, F, x, up, delta):
    """Both dual points of the certificate checked exactly; returns (f, lower)."""
    n = rows[0].size
    work, box, g, out = np.empty((13, n)), np.empty(3), np.empty(11), np.empty(3)
    x = np.ascontiguousarray(x, dtype=float)
    up = np.ascontiguousarray(up, dtype=float)
    # target_rtol = inf: only the first dual point, left in work for the check
    compiled["certificate"](*rows, F, x, up, delta, np.inf, work, box, g, out)
    f, lower = out[0], out[2]
    assert f == pytest.approx(_objective(rows, x), rel=1e-13)
    if lower > -np.inf:
        _exact_check(rows, F, x, up, box, work, lower)
    second = compiled["_candidate"](*rows[:3], rows[5], rows[6], x, up, box, 1, g[:8], g[8:],
                                    work, np.empty(3))
    if second > -np.inf:
        _exact_check(rows, F, x, up, box, work, second)
    return f, max(lower, second)


def _small_display(K, B, delay_s, cutoff, n):
    w = characterization_grid((0.5, 500.0), n, "log")
    s = 1j * w
    Z = 0.1 * s + 0.1 + (K + B * s) * np.exp(-s * delay_s) / (1 + s / cutoff) / s
    return Z, w


@settings(max_examples=25, deadline=None)
@given(K=st.floats(1.0, 1e5), B=st.floats(0.0, 20.0), delay_s=st.floats(0.0, 0.02),
       cutoff=st.floats(5.0, 5e3), weight=st.sampled_from(["linear", "log", "per_decade"]),
       where=st.sampled_from(["fit", "start", "perturbed", "random"]),
       seed=st.integers(0, 2**31))
def test_the_dual_point_is_feasible_and_its_bound_rigorous_in_exact_arithmetic(
        K, B, delay_s, cutoff, weight, where, seed):
    compiled = _compiled()
    Z, w = _small_display(K, B, delay_s, cutoff, 24)
    data, rows, F = _rows(Z, w, weight, None)
    upper = np.full(3, fast._FREE)
    fit = fast.solve_batch(Z, w, weight)
    x = fit.params[0] / data.scale[0]
    rng = np.random.default_rng(seed)
    if where == "start":
        x = fast._least_squares_start(data, upper)[0]
    elif where == "perturbed":
        x = x * (1 + rng.normal(0, 1e-6, 3))
    elif where == "random":
        x = np.abs(rng.lognormal(0, 1, 3))
    x = np.clip(x, 0, upper)
    f, lower = _certify_exactly(compiled, rows, F, x, upper, 1e-9)
    # weak duality against points the certificate never saw (the fit and random models)
    for trial in [fit.params[0] / data.scale[0], *np.abs(rng.lognormal(0, 1, (5, 3)))]:
        assert lower <= _objective(rows, trial) * (1 + 1e-13)


ADVERSARIAL = {
    # exact MBK with |Z| 1e-9 of elsewhere at the resonance (a grid point): the optimum is
    # 0 and the float64-only certificate once certified ADE 0.53 here (decision 0071)
    "near_zero_resonance": (lambda w: 0.1j * w + 1e-9 + 100.0 / (1j * w), (1.0, 1000.0),
                            "linear", "MBK"),
    "near_zero_per_decade": (lambda w: 0.1j * w + 1e-9 + 100.0 / (1j * w), (1.0, 1000.0),
                             "per_decade", "MBK"),
    # ten decades, per decade: scaled variables 1e12 apart
    "ten_decades": (lambda w: 1e-4j * w + 0.1 + 1e6 / (1j * w), (1e-3, 1e7), "per_decade",
                    "MBK"),
    # an active display (Re Z < 0 in the band): B held at its bound by the optimum
    "active": (lambda w: 0.1j * w - 0.5 * np.exp(-1j * w * 1e-3) + 50.0 / (1j * w),
               (1.0, 1000.0), "linear", "MBK"),
    "damper_only": (lambda w: 2.0 + 300.0 * np.exp(-0.01j * w) / (1j * w), (1.0, 1000.0),
                    "log", "B"),
}


@pytest.mark.parametrize("case", sorted(ADVERSARIAL))
def test_the_bound_is_rigorous_on_adversarial_problems(case):
    compiled = _compiled()
    make, band, weight, terms = ADVERSARIAL[case]
    w = characterization_grid(band, 31, "log")
    if case.startswith("near_zero"):
        w = np.sort(np.r_[w[np.abs(w / np.sqrt(1000.0) - 1) > 1e-6], np.sqrt(1000.0)])
    Z = make(w)
    _, _, p, upper = fast._prepare(w, weight, band, "trapezoid", terms)
    data = fast._Data(Z[None], w, p)
    rows = [np.ascontiguousarray(a[0], dtype=float) for a in
            (data.a_M, data.a_B, data.a_K, data.y_re, data.y_im, data.c, data.m)]
    F = float(data.F[0])
    fit = fast.solve_batch(Z, w, weight, terms=terms)
    best = fit.params[0] / data.scale[0]
    points = [best, fast._least_squares_start(data, upper)[0], best * 1.01,
              np.where(upper > 0, best * 0.5 + 1e-3, 0.0)]
    for x in points:
        for delta in (1e-3, 1e-9, 1e-15):
            f, lower = _certify_exactly(compiled, rows, F, np.clip(x, 0, upper), upper, delta)
            assert lower <= fit.ade[0] * (1 + 1e-9) + 1e-15 * F
    if case.startswith("near_zero"):  # the optimum is the exact model: ADE 0
        for x in points:
            _, lower = _certify_exactly(compiled, rows, F, np.clip(x, 0, upper), upper, 1e-9)
            assert lower <= 1e-12 * F


@pytest.mark.parametrize("weight", ["linear", "log", "per_decade"])
def test_double_double_and_extended_precision_certificates_agree(weight):
    # The compiled double-double certificate and the numpy longdouble one it replaced, on the
    # same points of full-size problems: the same objective; the double-double gap never
    # looser than the longdouble one by more than 1e-14 F, and both gaps within 1e-13 F of
    # each other wherever both certify (measured: where they differ more the longdouble is
    # the looser, e.g. 4.9e-12 F against 1.5e-14 F per decade, delay 2 ms).
    _compiled()
    w = characterization_grid((0.1, 1000.0), 1000)
    Zs = np.array([_display(w, td, fc) for td, fc in
                   [(0.0, 100.0), (0.005, 300.0), (0.01, 50.0), (0.002, 2000.0)]])
    fit = fast.solve_batch(Zs, w, weight)
    _, _, p, upper = fast._prepare(w, weight, None, "trapezoid", "MBK")
    data = fast._Data(Zs, w, p)
    for factor in (1.0, 1 + 1e-9, 1 + 1e-4):
        x = fit.params / data.scale * factor
        for delta in (1e-9, 1e-15):
            f_dd, gap_dd, lower_dd = fast._gap_dd(data, x, upper, np.full(len(Zs), delta))
            f_ld, gap_ld = fast._gap(data, x, upper, delta * data.m)
            np.testing.assert_allclose(f_dd, f_ld, rtol=1e-14)
            np.testing.assert_array_less(gap_dd, gap_ld + 1e-14 * data.F)
            # "certify" at the iteration's own stricter target (decision 0144)
            both = ((gap_dd <= fast._STOP_RTOL * f_dd + fast._STOP_ATOL * data.F)
                    & (gap_ld <= fast._STOP_RTOL * f_ld + fast._STOP_ATOL * data.F))
            np.testing.assert_array_less(np.abs(gap_dd - gap_ld)[both], 1e-13 * data.F[both])
            np.testing.assert_allclose(lower_dd, f_dd - gap_dd, rtol=1e-15, atol=1e-300)
