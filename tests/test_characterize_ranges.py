"""How well the data determine an MBK fit: each parameter's range within the fit's tolerance,
checked against an independent solve (plain cvxpy: the extreme parameter within that ADE)."""

from __future__ import annotations

import math
import warnings

import cvxpy as cp
import numpy as np
import pytest
from conftest import ROOT

from hapfid import load_scene
from hapfid.characterize import (
    MBKFit,
    ade,
    characterization_grid,
    fit_mbk,
    parameter_ranges,
    quadrature_weights,
    weight_values,
)
from hapfid.characterize.ranges import RANGE_TOL
from hapfid.exceptions import CharacterizationWarning
from hapfid.paper.fig06 import _impedance

BAND = (0.1, 1000.0)


@pytest.fixture(scope="module")
def display():
    """The Table 1 / Fig. 6 display on a smaller grid (the workflow's has 2000 points)."""
    scene = load_scene(ROOT / "config" / "scenes" / "table1_spring_damper.yaml")
    omega = characterization_grid(BAND, 800, "log", breakpoints=[0.1, 7.0, 210.0, 1000.0])
    return omega, _impedance(scene, omega, {"model": "continuous"})


def fit(display, terms):
    omega, Z = display
    with warnings.catch_warnings():
        # the display is active above 700 rad/s (Re Z < 0): the fit says so, not our subject
        warnings.simplefilter("ignore", CharacterizationWarning)
        return fit_mbk(Z, omega, "linear", BAND, terms=terms, ranges=True)


def profile_by_cvxpy(display, terms, j, value):
    """The least ADE of a model of ``terms`` with parameter j held at ``value``, by cvxpy."""
    omega, Z = display
    p = quadrature_weights(omega, BAND, "trapezoid") * weight_values("linear", omega)
    p = p / (BAND[1] - BAND[0])
    mag = np.abs(Z)
    scale = np.array([np.mean(mag / omega), np.mean(mag), np.mean(mag * omega)])
    x = cp.Variable(3, nonneg=True)
    params = cp.multiply(scale, x)
    re = (params[1] - Z.real) / mag
    im = (params[0] * omega - params[2] / omega - Z.imag) / mag
    err = cp.Variable(omega.size)
    constraints = [cp.SOC(err, cp.vstack([re, im]), axis=0), x[j] == value / scale[j]]
    constraints += [x[k] == 0 for k, t in enumerate("MBK") if t not in terms]
    problem = cp.Problem(cp.Minimize(p @ err), constraints)
    problem.solve(solver="CLARABEL", tol_gap_abs=1e-11, tol_gap_rel=1e-11, tol_feas=1e-11)
    assert problem.status in ("optimal", "optimal_inaccurate")
    return float(problem.value)


def test_the_damper_spring_refits_stiffness_is_not_determined_the_optimal_models_is(display):
    bk, mbk = fit(display, "BK"), fit(display, "MBK")
    lo, hi = bk.ranges[2]
    assert lo < bk.K_N_per_m < hi and (hi - lo) / bk.K_N_per_m > 0.05  # issue 30: flat in K
    lo, hi = mbk.ranges[2]
    assert lo < mbk.K_N_per_m < hi and (hi - lo) / mbk.K_N_per_m < 1e-3
    assert bk.ranges[0] == (0.0, 0.0)  # no mass term
    for f in (bk, mbk):
        error = ade(f.impedance(display[0]), display[1], display[0], "linear", BAND,
                    return_error=True)[1]
        assert f.range_tol == pytest.approx(max(RANGE_TOL, error))  # the zero model's ADE: 1
        for (a, b), v in zip(f.ranges, f.params, strict=True):
            assert a <= v <= b


@pytest.mark.parametrize(("terms", "j"), [("BK", 1), ("BK", 2), ("MBK", 0), ("MBK", 2)])
def test_range_ends_are_where_the_profile_by_cvxpy_leaves_the_tolerance(display, terms, j):
    f = fit(display, terms)
    cut = f.ade + f.range_tol
    lo, hi = f.ranges[j]
    step = 0.01 * (hi - lo)
    for end, out in ((lo, -1.0), (hi, 1.0)):
        if end == 0.0:  # the bound of the parameter's range: the profile is inside there
            assert profile_by_cvxpy(display, terms, j, 0.0) <= cut
            continue
        at = profile_by_cvxpy(display, terms, j, end)
        assert at == pytest.approx(cut, abs=2e-3 * f.range_tol)
        assert profile_by_cvxpy(display, terms, j, end - out * step) < cut
        assert profile_by_cvxpy(display, terms, j, end + out * step) > cut


def test_ranges_grow_with_the_tolerance_and_shrink_to_the_point(display):
    omega, Z = display
    f = fit(display, "BK")
    wide, middle, narrow = (parameter_ranges(f, Z, omega, "linear", tol=t)
                            for t in (1e-5, 1e-7, 1e-10))
    for j in (1, 2):
        assert wide[j][0] < middle[j][0] < narrow[j][0] <= f.params[j] <= narrow[j][1]
        assert narrow[j][1] < middle[j][1] < wide[j][1]
    # issue 30: "K = 11.5 at the same ADE within 2e-6" -- and K = 0 is then not excluded either
    assert parameter_ranges(f, Z, omega, "linear", tol=2e-5)[2][0] == 0.0


def test_fit_frame_keeps_the_ranges_and_reads_old_frames(display):
    f = fit(display, "BK")
    frame = f.to_frame()
    assert frame.loc[0, "K_min_N_per_m"] == f.ranges[2][0]
    assert set(frame.attrs["units"]) == set(frame.columns)
    assert MBKFit.from_frame(frame) == [f]
    old = frame.drop(columns=[c for c in frame if c[:2] in ("M_", "B_", "K_")
                              and ("_min_" in c or "_max_" in c)] + ["range_tol"])
    back = MBKFit.from_frame(old)[0]
    assert back.ranges == () and math.isnan(back.range_tol)
    assert f"within ADE + {f.range_tol:.2g}" in repr(f) and "K 0-" in repr(f)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CharacterizationWarning)
        plain = fit_mbk(display[1], display[0], "linear", BAND, terms="B")
    assert plain.ranges == () and "within ADE" not in repr(plain)
