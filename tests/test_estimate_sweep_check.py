"""The local polynomial estimate knows where its model fails (decision 0134, issue 30).

The family of ``benchmarks/sweep_family.py`` at CI size: 3 of its displays (closed-loop
damping ratio 0.03, the lightest, 0.1 and 0.5) x 50 runs of a short (10-20 s) sweep, against
scipy's Welch H1 on the same captures; and the checks of :mod:`hapfid._sweep_check` on one
noise-free capture of the lightest display, where the unchecked estimate is off by a third.
"""

from __future__ import annotations

import numpy as np
import pytest
from discrete_oracle import capture

import hapfid
import hapfid.estimate as est
from benchmarks.sweep_family import bias_condition, display, run_configuration, sweep_force
from hapfid._sweep_check import CHI2_95, check_local_polynomial
from hapfid.estimate import estimate_impedance, zoh_response

T = 0.001
CI_GRID = np.geomspace(5.0, 100.0, 30)
ENCODER_M = 6.98e-6  # the Phantom's q / sqrt(12) (decision 0132)


@pytest.mark.parametrize("zeta, method, duration_s, noise_m", [
    (0.03, "logarithmic", 20.0, ENCODER_M), (0.1, "linear", 10.0, 0.0),
    (0.5, "logarithmic", 10.0, ENCODER_M)])
def test_trusted_bias_is_within_one_percent_or_the_peers(zeta, method, duration_s, noise_m):
    # The condition, |mean(Z_hat) / Z - 1| <= max(1 %, the Welch H1 peer's bias) at
    # every trusted frequency, read against 3 Monte-Carlo errors of the 50-run mean. Without
    # the checks the lightest display fails it (measured: 47 % at 17.3 rad/s, the peer 25 %).
    res = run_configuration(display(zeta, noise_m), method, duration_s, 50, grid=CI_GRID)
    c = bias_condition(res)
    assert c["keep"].sum() >= 15
    excess = (c["bias"] - c["limit"] - 3.0 * c["bias_se"])[c["keep"]]
    assert np.all(excess <= 0.0), (CI_GRID[c["keep"]][excess > 0], c["bias"][c["keep"]])


def _checked(cap, grid, monkeypatch):
    """The estimate, and the local estimate before and after the checks, on ``grid``."""
    seen = {}

    def spy(sweep, F, M, dw, omega, welch):
        seen["raw"] = {k: np.copy(v) for k, v in sweep.items()}
        seen["checked"] = check_local_polynomial(sweep, F, M, dw, omega, welch)
        return seen["checked"]

    monkeypatch.setattr(est, "check_local_polynomial", spy)
    r = estimate_impedance(cap, omega=grid)
    assert r.settings["sweep"] == "local_polynomial"
    return r, seen["raw"], seen["checked"]


def truth(sc, w):
    return hapfid.closed_loop_impedance(sc, w, "hybrid", human_force="held") * zoh_response(w, T)


def test_a_lightly_damped_resonance_is_narrowed_or_rejected(monkeypatch):
    # Noise-free 60 s log chirp of the zeta = 0.03 display: unchecked, the local estimate is
    # off by more than 10 % near the resonance, beyond twice its band; checked, every
    # frequency it keeps is within its band (noise-free, the band is the bias it detects),
    # some by a narrower window, and the rejected ones keep the segment-averaged estimate.
    sc = display(0.03)
    grid = np.geomspace(10.0, 25.0, 16)
    cap = capture(sc, sweep_force("logarithmic", 60.0, 1), seed=1)
    G_true = 1.0 / (1j * grid * truth(sc, grid))
    r, raw, checked = _checked(cap, grid, monkeypatch)
    raw_err = np.abs(raw["G"] / G_true - 1.0)
    raw_band = CHI2_95 * raw["rel"] + raw["approx"]
    assert np.any(raw["valid"] & (raw_err > 0.1) & (raw_err > 2.0 * raw_band))
    kept = checked["valid"]
    err = np.abs(checked["G"] / G_true - 1.0)[kept]
    assert kept.sum() >= 8 and np.all(err <= (CHI2_95 * checked["rel"] + checked["approx"])[kept])
    assert np.any(checked["half_bins"][kept] < raw["half_bins"][kept])
    assert checked["rejected"].any()
    np.testing.assert_array_equal(r.Z[kept], 1.0 / (1j * grid[kept] * checked["G"][kept]))


def test_a_well_damped_display_keeps_the_local_estimate(monkeypatch):
    # zeta = 0.5 with encoder noise: nothing is rejected and at most a few windows are
    # narrowed (the noise's false alarms of a 95 % test).
    sc = display(0.5, ENCODER_M)
    grid = np.geomspace(3.0, 150.0, 30)
    cap = capture(sc, sweep_force("logarithmic", 30.0, 2), seed=2, noise_m=ENCODER_M)
    _, raw, checked = _checked(cap, grid, monkeypatch)
    assert raw["valid"].sum() >= 20 and not checked["rejected"].any()
    narrowed = checked["half_bins"] < raw["half_bins"]
    assert narrowed[raw["valid"]].mean() <= 0.2
