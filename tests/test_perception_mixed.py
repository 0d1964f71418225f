"""Participant-aware statistics: the mixed model and the participant jackknife against peers,
and the coverage they restore where the paper-style pooled intervals lose it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from perception_support import model, theory
from scipy import optimize, stats

import hapfid.perception.mixed as mixed_module
from hapfid.exceptions import StatisticsError
from hapfid.perception import (
    analyze,
    assemble_trials,
    collect_trials,
    fit_linear,
    fit_sigmoid,
    participant_means,
    synthesize_trials,
)
from hapfid.perception.mixed import (
    analyze_participants,
    fit_linear_mixed,
    fit_sigmoid_clustered,
    slope_score_interval,
    table2_participant_aware,
)
from hapfid.perception.statistics import sigmoid


def one_experiment(layer, name, seed, **changes):
    m = model(seed=seed, only=[name], **changes)
    return assemble_trials(synthesize_trials(layer, m), layer)


def random_lines(seed, n=10, levels=6, slope_sd=0.4, noise=0.3):
    """Participants with their own intercept and slope: random effects well inside their space."""
    rng = np.random.default_rng(seed)
    x = np.arange(float(levels))
    a = 2 + rng.normal(0, 1, n)
    b = -0.5 + rng.normal(0, slope_sd, n)
    y = a[:, None] + b[:, None] * x[None, :] + rng.normal(0, noise, (n, levels))
    return np.tile(x, n), y.ravel(), np.repeat([f"p{i}" for i in range(n)], levels)


def test_balanced_mixed_model_is_the_two_stage_interval_by_scipy():
    x, y, g = random_lines(0)
    fit = fit_linear_mixed(x, y, g, names=("b", "a"), confidence=0.9)
    # peer: scipy's line per participant, then a t interval over participants
    lines = np.array([stats.linregress(x[g == p], y[g == p])[:2] for p in np.unique(g)])
    for k, name in enumerate(("b", "a")):
        mean, se = lines[:, k].mean(), stats.sem(lines[:, k])
        low, high = stats.t.interval(0.9, len(lines) - 1, loc=mean, scale=se)
        p = fit[name]
        np.testing.assert_allclose([p.estimate, p.ci_low, p.ci_high], [mean, low, high],
                                   rtol=1e-10)
    # in a balanced design the estimates are the pooled least-squares ones
    pooled = fit_linear(x, y, names=("b", "a"))
    np.testing.assert_allclose([fit["b"].estimate, fit["a"].estimate],
                               [pooled["b"].estimate, pooled["a"].estimate], rtol=1e-10)
    assert "t(9)" in fit.method and fit.n_participants == 10


@pytest.mark.parametrize("seed", [0, 1])
def test_mixedlm_agrees_with_the_two_stage_interval_when_its_variances_are_interior(seed):
    x, y, g = random_lines(seed)
    fit = fit_linear_mixed(x, y, g, names=("b", "a"))
    assert fit.notes == ()
    for ours, mixed in zip(fit.parameters, fit.mixedlm_parameters, strict=True):
        assert mixed.estimate == pytest.approx(ours.estimate, rel=1e-9)
        # the same REML covariance, up to the optimizer's tolerance
        assert mixed.ci_high - mixed.ci_low == pytest.approx(ours.ci_high - ours.ci_low,
                                                             rel=1e-2)


def test_unbalanced_design_uses_mixedlm():
    x, y, g = random_lines(3)
    keep = np.ones(x.size, bool)
    keep[[0, 13, 27]] = False  # three participants miss one level each
    fit = fit_linear_mixed(x[keep], y[keep], g[keep])
    assert fit.method.startswith("MixedLM REML, random intercept + slope")
    assert fit.parameters == fit.mixedlm_parameters
    assert fit["slope"].ci_low < -0.5 < fit["slope"].ci_high


def test_mixed_model_refuses_too_few_participants_or_levels():
    x, y, g = random_lines(0, n=2)
    with pytest.raises(StatisticsError, match=">= 3 participants"):
        fit_linear_mixed(x, y, g)
    x, y, g = random_lines(0, levels=1)
    with pytest.raises(StatisticsError, match=">= 2 distinct x"):
        fit_linear_mixed(x, y, g, mixedlm=False)


def test_participant_bias_widens_the_intercept_not_the_point_estimate():
    trials = one_experiment(theory(), "delay_damping", seed=4)
    pooled = analyze(trials)["delay_damping"].fit
    aware = analyze_participants(trials)["delay_damping"].fit
    for name in ("beta", "B_0"):
        assert aware[name].estimate == pytest.approx(pooled[name].estimate, rel=1e-9)
    width = {f: f["B_0"].ci_high - f["B_0"].ci_low for f in (pooled, aware)}
    assert width[aware] > 1.3 * width[pooled]


def test_participant_aware_intervals_keep_their_coverage_under_a_participant_bias():
    # The case the pooled intervals fail (tests/test_perception_statistics.py: B_0 below 80 %,
    # 68 % in the issue): 15 % participant bias. 80 studies at a true 95 % fall below 88 %
    # with probability < 1 %.
    layer = theory(delay_damping=lambda td: 1.6 - 25.0 * td)
    m = model(only=["delay_damping"], participants=8)
    hits = []
    for seed in range(80):
        cells = participant_means(assemble_trials(
            synthesize_trials(layer, replace(m, seed=seed)), layer))
        fit = fit_linear_mixed(cells["x"] * 1e3, cells["value"], cells["participant"],
                               names=("beta", "B_0"), mixedlm=False)
        hits.append([fit["beta"].ci_low <= -0.025 <= fit["beta"].ci_high,
                     fit["B_0"].ci_low <= 1.6 <= fit["B_0"].ci_high])
    slope, intercept = np.mean(hits, axis=0)
    assert slope >= 0.88 and intercept >= 0.88, (slope, intercept)


# --- sigmoid ---------------------------------------------------------------------------------


def sigmoid_points(seed, n=8, bias=0.15):
    rng = np.random.default_rng(seed)
    x = np.log10([0.1, 1.0, 5.0, 10.0, 50.0, 150.0])
    scale = 1 + rng.normal(0, bias, (n, 1))
    y = scale * sigmoid(x, 0.2, 1.5, 0.5, 2.0)[None, :] + rng.normal(0, 0.08, (n, x.size))
    return np.tile(x, n), y.ravel(), np.repeat(np.arange(n), x.size)


def test_sigmoid_jackknife_by_hand():
    x, y, g = sigmoid_points(1)
    fit = fit_sigmoid_clustered(x, y, g, names=("lo", "hi", "mid", "s"))
    full = [p.estimate for p in fit_sigmoid(x, y).parameters]
    np.testing.assert_allclose([p.estimate for p in fit.parameters], full, rtol=1e-12)
    loo = np.array([[p.estimate for p in fit_sigmoid(x[g != k], y[g != k]).parameters]
                    for k in range(8)])
    se = np.sqrt(7 / 8 * ((loo - loo.mean(axis=0)) ** 2).sum(axis=0))
    q = stats.t.ppf(0.975, 7)
    np.testing.assert_allclose([p.ci_low for p in fit.parameters][:3], full[:3] - q * se[:3],
                               rtol=1e-9)
    np.testing.assert_allclose([p.ci_high for p in fit.parameters][:3], full[:3] + q * se[:3],
                               rtol=1e-9)
    assert fit.method.startswith("pooled fit; leave-one-participant-out jackknife, t(7); "
                                 "slope: participant score test inverted, t(7)")


def score_t_by_scipy(x, y, g, slope):
    """Peer of the slope's score test: scipy refit with the slope held, numeric Jacobian."""
    full = fit_sigmoid(x, y).parameters
    p0 = [full[0].estimate, full[1].estimate, full[2].estimate]
    popt, _ = optimize.curve_fit(lambda v, a, b, c: sigmoid(v, a, b, c, slope), x, y, p0=p0,
                                 xtol=1e-13, ftol=1e-13, maxfev=20000)
    theta = np.r_[popt, slope]
    h = 1e-6 * np.maximum(1.0, np.abs(theta))
    jac = np.stack([(sigmoid(x, *(theta + h[i] * np.eye(4)[i]))
                     - sigmoid(x, *(theta - h[i] * np.eye(4)[i]))) / (2 * h[i])
                    for i in range(4)], axis=1)
    r = y - sigmoid(x, *theta)
    scores = np.array([jac[g == k].T @ r[g == k] for k in np.unique(g)])
    info = jac.T @ jac
    u = scores[:, 3] - scores[:, :3] @ np.linalg.solve(info[:3, :3], info[:3, 3])
    return u.mean() / stats.sem(u)


@pytest.mark.parametrize("seed", [1, 3])
def test_slope_interval_ends_where_the_score_test_rejects_by_scipy(seed):
    x, y, g = sigmoid_points(seed)
    fit = fit_sigmoid_clustered(x, y, g)
    s = fit.parameters[3]
    q = stats.t.ppf(0.975, 7)
    assert 0 < s.ci_low < s.estimate < s.ci_high
    assert abs(score_t_by_scipy(x, y, g, s.estimate)) < 1e-4  # the estimate solves the score
    for end in (s.ci_low, s.ci_high):
        if np.isfinite(end):
            assert abs(score_t_by_scipy(x, y, g, end)) == pytest.approx(q, rel=1e-4)
    direct = slope_score_interval(x, y, g, [p.estimate for p in fit.parameters],
                                  confidence=0.8)
    assert s.ci_low < direct[0] < direct[1] < s.ci_high  # a lower level, a narrower interval


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**31), n=st.integers(4, 12), bias=st.floats(0.0, 0.3))
def test_slope_score_intervals_hold_the_estimate_and_nest(seed, n, bias):
    x, y, g = sigmoid_points(seed, n=n, bias=bias)
    est = [p.estimate for p in fit_sigmoid(x, y).parameters]
    wide = slope_score_interval(x, y, g, est, confidence=0.95)
    narrow = slope_score_interval(x, y, g, est, confidence=0.8)
    assert wide[0] <= narrow[0] <= est[3] <= narrow[1] <= wide[1]


def test_slope_score_interval_holds_its_coverage():
    # Nominal 95 %: 40 studies with fewer than 34 hits has probability < 1 % (the benchmark
    # measures it over 500 studies of the paper's design, decision record 0125).
    hits = []
    for seed in range(40):
        x, y, g = sigmoid_points(200 + seed)
        s = fit_sigmoid_clustered(x, y, g).parameters[3]
        hits.append(s.ci_low <= 2.0 <= s.ci_high)
    assert np.sum(hits) >= 34, np.sum(hits)


def test_sigmoid_bootstrap_is_seeded_and_brackets_the_estimate():
    x, y, g = sigmoid_points(2)
    a = fit_sigmoid_clustered(x, y, g, method="bootstrap", n_boot=60, seed=5)
    b = fit_sigmoid_clustered(x, y, g, method="bootstrap", n_boot=60, seed=5)
    c = fit_sigmoid_clustered(x, y, g, method="bootstrap", n_boot=60, seed=6)
    assert a == b and a != c
    assert all(p.ci_low < p.estimate < p.ci_high for p in a.parameters)
    with pytest.raises(ValueError, match="method"):
        fit_sigmoid_clustered(x, y, g, method="sandwich")


def test_sigmoid_plateau_coverage_is_restored_under_a_participant_bias():
    # Pooled intervals of B_highf hold ~75 % here (benchmarks/perception_calibration.py); the
    # jackknife's must hold its nominal 95 %: 60 studies below 85 % with probability < 1 %.
    truth = (0.2, 1.5, 0.5, 2.0)
    pooled, aware = [], []
    for seed in range(60):
        x, y, g = sigmoid_points(100 + seed)
        p = fit_sigmoid(x, y).parameters[1]
        a = fit_sigmoid_clustered(x, y, g).parameters[1]
        pooled.append(p.ci_low <= truth[1] <= p.ci_high)
        aware.append(a.ci_low <= truth[1] <= a.ci_high)
    assert np.mean(aware) >= 0.85 and np.mean(pooled) < 0.85, (np.mean(aware), np.mean(pooled))


# --- the participant-aware table -------------------------------------------------------------


@pytest.mark.dispatch
def test_participant_aware_table_sits_beside_table2():
    trials = collect_trials([], theory(), model())
    pooled = analyze(trials)
    table = table2_participant_aware(pooled, analyze_participants(trials))
    assert len(table) == 8
    assert list(table["parameter"]) == [
        "alpha (N/m per ms)", "K_0 (N/m)", "beta (Ns/m per ms)", "B_0 (Ns/m)",
        "B_lowf (Ns/m)", "B_highf (Ns/m)", "f_bar (log10 Hz)", "B_slope (per decade)",
    ]
    b0 = pooled["delay_damping"].fit["B_0"]
    row = table.set_index("parameter").loc["B_0 (Ns/m)"]
    assert (row["estimate"], row["CI low (paper, pooled)"]) == (b0.estimate, b0.ci_low)
    assert row["CI low (participant-aware)"] < b0.ci_low
    methods = table.groupby("experiment", sort=False)["participant-aware method"].first()
    assert methods.str.contains("random intercept \\+ slope").sum() == 2
    assert methods.str.contains("jackknife, t\\(15\\)").sum() == 1
    assert isinstance(table, pd.DataFrame) and (table["participants"] == 16).all()
    ends = table.set_index("parameter")["participant-aware unbounded end"]
    assert set(ends) <= {"", "low", "high", "low and high"}


# --- the slope's score interval at its numerical edges (issues 26 and 30) ---------------------

#: The release's Fig. 8c theory layer (results/0.1.0/fig08/fig08c_theory.parquet), rounded.
RELEASE_CUTOFF_DAMPING = np.array([0.08918, 0.236163, 1.177703, 1.472329, 1.582833, 1.586821])


def release_like_sigmoid_points():
    """The release's cut-off experiment: the config's participants on its theory layer."""
    layer = theory(cutoff_damping=lambda f: RELEASE_CUTOFF_DAMPING)
    means = participant_means(one_experiment(layer, "cutoff_damping", seed=2015))
    return (np.log10(means["x"].to_numpy(float)), means["value"].to_numpy(float),
            means["participant"].to_numpy())


@pytest.mark.dispatch
def test_release_slope_interval_is_unbounded_above_where_the_score_is_rounding_noise():
    # The score statistic tends to a limit inside the critical values as the curve steepens
    # into a step (t -> -1.873 here), and beyond some slope it is rounding noise: the old
    # search reported that noise's first crossing, 56.22 per decade, as the upper end.
    x, y, g = release_like_sigmoid_points()
    est = [p.estimate for p in fit_sigmoid(x, y).parameters]
    search = mixed_module._slope_score_search(x, y, g, est)
    low, high = search.interval
    assert 0 < low < est[3] and high == np.inf
    assert search.why == ("", "no slope in the search is rejected stably")
    steep = search.slopes > 3 * est[3]
    decided = steep & (search.verdict != 0)
    assert decided.any() and (search.verdict[decided] == -1).all()
    np.testing.assert_allclose(search.t[decided][-5:], search.t[decided][-1], atol=1e-6)
    assert abs(score_t_by_scipy(x, y, g, low)) == pytest.approx(search.critical, rel=1e-4)
    # where the rounding bound is small the noise-free statistic is what scipy's refit finds
    k = int(np.flatnonzero(decided)[0])
    assert search.t[k] == pytest.approx(score_t_by_scipy(x, y, g, search.slopes[k]), abs=1e-5)
    fit = fit_sigmoid_clustered(x, y, g, names=("B_lowf", "B_highf", "f_bar", "B_slope"))
    assert fit.unbounded == (("B_slope", "high"),) and fit.bounded("B_slope") == (True, False)
    assert any("upper end unbounded" in n for n in fit.notes)


def release_like_points_and_study(seed):
    return release_like_sigmoid_points() if seed is None else sigmoid_points(seed)


def assert_stable_under_perturbed_starts(x, y, g, seed, draws=6):
    est = np.array([p.estimate for p in fit_sigmoid(x, y).parameters])
    base = slope_score_interval(x, y, g, est)
    rng = np.random.default_rng(seed)
    for _ in range(draws):
        moved = slope_score_interval(x, y, g, est * (1 + 1e-7 * rng.choice([-1.0, 1.0], 4)))
        for a, b, edge in zip(base, moved, (0.0, np.inf), strict=True):
            if a == edge:
                assert b == edge
            else:
                assert b == pytest.approx(a, rel=1e-6)


@pytest.mark.dispatch
@pytest.mark.parametrize("seed", [None, 1, 3, 7])
def test_slope_interval_is_stable_under_perturbations_of_its_start(seed):
    # Issue 30: the ends move by at most 1e-6 relative under 1e-7 relative perturbations of
    # the starting estimate, or the interval is reported unbounded (in every perturbed run).
    x, y, g = release_like_points_and_study(seed)
    assert_stable_under_perturbed_starts(x, y, g, 0 if seed is None else seed)


@settings(max_examples=4, deadline=None)
@given(seed=st.integers(0, 2**31), n=st.integers(4, 12), bias=st.floats(0.0, 0.3))
def test_slope_interval_of_any_study_is_stable_under_perturbations_of_its_start(seed, n, bias):
    x, y, g = sigmoid_points(seed, n=n, bias=bias)
    assert_stable_under_perturbed_starts(x, y, g, seed, draws=3)


@pytest.mark.dispatch
def test_score_statistic_gives_nan_not_an_error_on_nan_and_degenerate_rows():
    x, y, g = sigmoid_points(1)
    member = np.eye(8)[np.unique(g, return_inverse=True)[1]]
    est = np.array([p.estimate for p in fit_sigmoid(x, y).parameters])
    rows = np.array([
        est,
        [np.nan, est[1], est[2], est[3]],  # a refit that broke down
        [est[0], est[1], np.inf, est[3]],
        [est[0], est[0], est[2], est[3]],  # high == low: the slope does not enter the curve
        [est[0], est[1], est[2], 0.0],  # zero slope: a constant curve
        [est[0], est[1], 50.0, est[3]],  # every point saturated: the columns are dependent
        [est[0], est[1], est[2], 1e6],  # a step: the slope's column underflows
    ])
    t, noise = mixed_module._score_t(x, y, member, rows)
    assert abs(t[0]) < 1e-3 and noise[0] < 1e-8  # the estimate solves the score equation
    assert np.isnan(t[1:5]).all() and np.isinf(noise[1:5]).all()
    for k in (5, 6):  # NaN, or a value whose bound says it is noise
        assert np.isnan(t[k]) or noise[k] > 1.0, (t[k], noise[k])
    # a batch of nothing but bad rows, and an empty batch
    t, noise = mixed_module._score_t(x, y, member, rows[1:5])
    assert np.isnan(t).all()
    assert mixed_module._score_t(x, y, member, np.zeros((0, 4)))[0].shape == (0,)


@pytest.mark.dispatch
def test_refit_with_the_slope_held_is_finite_and_flags_what_it_cannot_fit():
    x, y, g = sigmoid_points(1)
    est = np.array([p.estimate for p in fit_sigmoid(x, y).parameters])
    slopes = est[3] * np.geomspace(1e-4, 1e4, 41)
    theta, status = mixed_module._refit_slope_fixed(x, y, slopes)
    assert np.isfinite(theta).all() and np.array_equal(theta[:, 3], slopes)
    regular = status == mixed_module._REFIT_OK
    assert regular[20]  # at the estimate: the pooled fit again
    np.testing.assert_allclose(theta[20], est, rtol=1e-6)
    # Where regular, no (low, high, mid) near it fits better (scipy's refit from there). Very
    # shallow slopes send the plateaus off to +-1e11 (the best curve is the exponential limit
    # of a far midpoint), where the sum of squares cannot be compared to 1e-9; there the
    # score's rounding bound must say that its statistic is noise.
    sane = regular & (np.abs(theta[:, :2]) < 1e3).all(axis=1)
    assert sane[16:30].all()
    member = np.eye(8)[g]
    _, noise = mixed_module._score_t(x, y, member, theta[regular & ~sane])
    assert (noise > 1e-3).all()
    for k in np.flatnonzero(sane)[::3]:
        s = slopes[k]
        popt, _ = optimize.curve_fit(lambda v, a, b, c, s=s: sigmoid(v, a, b, c, s), x, y,
                                     p0=theta[k, :3], xtol=1e-14, ftol=1e-14, maxfev=20000)
        ours = ((y - sigmoid(x, *theta[k])) ** 2).sum()
        assert ours <= ((y - sigmoid(x, *popt, s)) ** 2).sum() * (1 + 1e-9)
    # flat data: no curve is better than another, nothing breaks
    theta, status = mixed_module._refit_slope_fixed(x, np.full_like(y, 0.7), slopes[:5])
    assert np.isfinite(theta).all() and (status == mixed_module._REFIT_DEGENERATE).all()


@pytest.mark.dispatch
def test_slope_interval_of_degenerate_input_is_nan_or_unbounded_never_an_error():
    x, y, g = sigmoid_points(1)
    est = [p.estimate for p in fit_sigmoid(x, y).parameters]
    for bad in ([np.nan, *est[1:]], [*est[:3], 0.0], [*est[:3], -1.0]):
        assert np.isnan(slope_score_interval(x, y, g, bad)).all()
    y_nan = y.copy()
    y_nan[3] = np.nan
    assert np.isnan(slope_score_interval(x, y_nan, g, est)).all()
    # flat data: the slope is not identified, nothing is rejected
    assert slope_score_interval(x, np.full_like(y, 0.7), g, est) == (0.0, np.inf)
    # three levels for four parameters: the curve fits them exactly, the score is zero
    keep = np.isin(x, np.unique(x)[:3])
    low, high = slope_score_interval(x[keep], y[keep], g[keep], est)
    assert (low, high) == (0.0, np.inf)


def test_participant_aware_frame_marks_unbounded_ends_and_round_trips():
    x, y, g = release_like_sigmoid_points()
    fit = fit_sigmoid_clustered(x, y, g, names=("B_lowf", "B_highf", "f_bar", "B_slope"))
    stats_ = mixed_module.ParticipantStatistics("cutoff_damping", fit)
    frame = stats_.to_frame()
    row = frame.set_index("parameter").loc["B_slope"]
    assert row["ci_high"] == np.inf and not row["ci_high_bounded"] and row["ci_low_bounded"]
    assert frame.loc[frame["parameter"] != "B_slope", ["ci_low_bounded",
                                                       "ci_high_bounded"]].all().all()
    assert set(frame.attrs["units"]) == set(frame.columns)
    assert mixed_module.ParticipantStatistics.from_frame(frame) == [stats_]
