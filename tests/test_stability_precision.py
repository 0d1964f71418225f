"""Stability verdicts at the unit circle against 50-digit poles (decision 0150).

The CI slice of ``benchmarks/stability_precision.py`` (which runs the whole suite): the
reference poles are built independently (``benchmarks/_stability_suite.py``: the device from
``mpmath.expm``, the polynomial multiplied out at 50 digits, ``mpmath.polyroots``).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
import pytest

from benchmarks._stability_suite import NANOSECOND, STIFF, Case, reference_device, reference_gap
from hapfid.effects import by_stage
from hapfid.exceptions import StabilityWarning
from hapfid.simulation.linear import LoopPolynomials
from hapfid.simulation.plant import Plant, zoh_transfer_mp
from hapfid.theory import _certified as cert
from hapfid.theory import stability as stab

#: A slice of the suite: the issue's two displays, the collapse at 1 ns and 10 ms with a
#: filter and a 56-sample delay (degree 59), and a stiffness edge at 1 us.
SLICE = [
    NANOSECOND,
    replace(NANOSECOND, name="issue T=1ns with filter", cutoff_rad_s=125.0),
    replace(NANOSECOND, name="issue T=1ns k=56", delay_samples=56),
    Case("collapse T=10ms w0=125 k=56", T=1e-2, cutoff_rad_s=125.0, delay_samples=56),
    Case("collapse T=1us w0=125 k=8", T=1e-6, cutoff_rad_s=125.0, delay_samples=8),
    STIFF,
]


@pytest.mark.parametrize("case", SLICE, ids=lambda c: c.name)
def test_verdict_and_modulus_agree_with_50_digit_poles(case):
    scene = case.scene()
    start = time.perf_counter()
    verdict = stab.stability_verdict(scene)
    seconds = time.perf_counter() - start
    report = stab.stability_report(scene, margins=False)
    gap = reference_gap(case)
    assert verdict == ("stable" if gap < 0 else "unstable")
    assert report.verdict == verdict and report.stable == (verdict == "stable")
    # |z| - 1 to 1e-9 relative (where |z| itself rounds to 1 +- a few ulps); |z| as double
    # eigenvalues give it where their bound decides, else to the last bit
    assert report.max_pole_modulus_minus_one == pytest.approx(gap, rel=1e-9, abs=1e-13)
    assert stab.max_pole_modulus(scene) == pytest.approx(1 + gap, abs=1e-13)
    assert seconds < 10.0


def test_the_issue_display_at_one_nanosecond_is_stable():
    # double precision puts a pole at |z| = 1 + 1.6e-8; every pole is at 1 - 5.5e-9
    scene = NANOSECOND.scene()
    den, _ = stab._Loop(scene).double(np.array([NANOSECOND.K]), np.array([NANOSECOND.B]))
    assert np.abs(stab._roots(den, [False])).max() > 1.0 + 1e-8
    assert stab.is_stable(scene)
    poles = stab.closed_loop_poles(scene)
    assert np.abs(poles[:2]) == pytest.approx(1 - 5.5e-9, abs=1e-15)


def test_batch_and_single_verdicts_agree_near_the_boundary():
    # Both sides of stiffness edges bisected to 1e-12 and the collapse at 1 ns: the margin
    # searches' Schur-Cohn batch and the single verdict (roots) say the same, and so does the
    # reference.
    cases = []
    for T, cutoff, k in ((1e-7, None, 0), (1e-3, 1000.0, 2)):
        base = Case(f"edge T={T:g}", K=1.0, T=T, cutoff_rad_s=cutoff, delay_samples=k)
        cases += list(_bracket(base))
    cases += [NANOSECOND, STIFF]
    for case in cases:
        scene = case.scene()
        single = stab.stability_verdict(scene)
        batch = cert.NAMES[int(stab._stable_batch([stab._Loop(scene)], case.K, case.B)[0])]
        assert single == batch, case
        assert single == ("stable" if reference_gap(case) < 0 else "unstable"), case


def _bracket(case: Case, rel: float = 1e-12) -> tuple[Case, Case]:
    lo, hi = case.K, case.K
    while stab.stability_verdict(replace(case, K=hi).scene()) == "stable":
        lo, hi = hi, 2 * hi
    while hi / lo - 1 > rel:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if stab.stability_verdict(replace(case, K=mid).scene()) == \
            "stable" else (lo, mid)
    return replace(case, K=lo), replace(case, K=hi)


def test_the_old_schur_cohn_was_wrong_where_the_bounded_one_is_right():
    # The issue's stiff display just inside its edge: |z| - 1 = -5.5e-13. The plain step-down
    # calls it unstable; the verdicts with a bound do not.
    scene = STIFF.scene()
    loop = stab._Loop(scene)
    den, _ = loop.double(np.array([STIFF.K]), np.array([STIFF.B]))
    assert not cert._schur(den)[0]
    assert reference_gap(STIFF) < 0
    assert stab._stable_batch([loop], STIFF.K, STIFF.B)[0] == cert.STABLE


def test_longest_sample_period_is_the_50_digit_edge():
    # 3.99957 us before (the plain step-down); 4.0000028 us at 60 digits (the issue)
    edge = stab.longest_sample_period_s(STIFF.scene())
    assert edge == pytest.approx(4.0000028e-6, rel=1e-7)
    assert reference_gap(replace(STIFF, T=edge)) < 0
    assert reference_gap(replace(STIFF, T=edge * (1 + 1e-9))) > 0


def test_margin_searches_are_bounded_at_one_nanosecond():
    # it ran past 240 s: the delay search looked up to 8.8e7 samples
    scene = NANOSECOND.scene()
    start = time.perf_counter()
    report = stab.stability_report(scene)
    assert time.perf_counter() - start < 60.0
    assert report.verdict == "stable" and report.largest_delay_stopped == "undecided"
    assert report.largest_delay_samples >= 20
    assert reference_gap(replace(NANOSECOND, delay_samples=report.largest_delay_samples)) < 0
    assert report.longest_sample_period_capped  # stable to 1000 T: a lower bound
    assert ">= " in report.format() and "undecided" in report.format()


def test_a_marginal_display_is_undecided():
    # a free mass without damping, spring or damper: a double pole at z = 1 (one divided out)
    case = Case("free mass", b=0.0, K=0.0, B=0.0, T=1e-3)
    scene = case.scene()
    assert stab.stability_verdict(scene) == "undecided"
    with pytest.warns(StabilityWarning, match="undecided"):
        assert not stab.is_stable(scene)
    report = stab.stability_report(scene, margins=False)
    assert report.verdict == "undecided" and "UNDECIDED" in report.format()


@pytest.mark.parametrize("m, b, T", [(0.1, 0.1, 1e-3), (0.05, 0.02, 4e-6), (0.1, 0.0, 1e-3),
                                     (1e-4, 1.0, 1e-2), (0.1, 0.1, 1e-9)])
def test_extended_precision_device_is_the_matrix_exponentials(m, b, T):
    # the closed forms (series as T -> 0) against mpmath.expm, both at 256 bits
    import mpmath

    with mpmath.workprec(256):
        num, den = zoh_transfer_mp(m, b, T, mpmath.mp)
        gn, gd = reference_device(m, b, T)
        for ours, ref in ((num, gn), (den, gd)):  # expm is accurate to its largest entry
            scale = max(abs(y) for y in ref)
            for x, y in zip(ours, ref, strict=True):
                assert abs(x - y) <= mpmath.mpf(10) ** -60 * scale
    pn, pd = Plant.from_device(m, b, T).transfer()
    assert [float(x) for x in num] == pytest.approx(pn, rel=1e-9, abs=0)


def test_extended_precision_loop_is_the_double_loop():
    case = Case("x", K=300.0, B=1.5, T=1e-3, cutoff_rad_s=200.0, delay_samples=3)
    scene = case.scene()
    import mpmath

    loop = stab._Loop(scene)
    with mpmath.workprec(192):
        c, _ = loop.builder(case.K, case.B, False)(192)
    poly = LoopPolynomials(Plant.from_device(case.m, case.b, case.T), case.K, case.B,
                           by_stage(scene.effects))
    assert [float(x) for x in c] == pytest.approx(poly.den, rel=1e-12, abs=1e-15)


def test_delay_margin_in_samples_and_rounded():
    # 18 x 0.5 ms: 0.009 s, not 0.009000000000000001
    assert stab._delay_value(18, 5e-4) == 0.009
    report = stab.stability_report(replace(STIFF, T=1e-3, K=300.0, B=0.2, m=0.15, b=0.2,
                                           cutoff_rad_s=None).scene())
    assert report.largest_delay_samples is not None
    assert report.largest_delay_s == stab._delay_value(report.largest_delay_samples, 1e-3)
    assert report.to_dict()["largest_delay_samples"] == report.largest_delay_samples
