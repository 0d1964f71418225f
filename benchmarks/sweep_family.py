"""The default estimator on sweeps of a family of displays, against scipy's Welch H1.

Run: ``.venv/bin/python -m benchmarks.sweep_family [--runs N] [--zetas ...] [--tag T]``.
Writes ``results/benchmarks/sweep_family{_T}.csv`` (one row per configuration, quantity and
frequency), ``sweep_family{_T}_coverage.csv`` (coverage pooled per display and decade) and
``sweep_family{_T}_summary.csv`` (per configuration: the acceptance conditions of issue 30,
item 1). Decision 0134 records what it measured.

The family (held-out, not the paper's): one device (m = 150 g, b = 0.2 N s/m, K = 30 N/m,
w0 = 60 rad/s, t_d = 8 ms, T = 1 ms: the chirp scene of ``estimator_peer``) whose virtual
damping B is set so that the closed loop's resonance (the oscillatory pole pair of lowest
frequency, about 14 rad/s) has the damping ratio ``zeta`` of :data:`ZETAS`, 0.03 to 0.5;
each display is swept 0.2-30 Hz by a linear and by a logarithmic chirp (random phase per
run), slow (60 s) and fast (20 s), without and with encoder noise (6.98 um RMS of position
noise, the Phantom's q / sqrt(12) of decision 0132). 6 displays x 2 x 2 x 2 = 48
configurations; the full size is 400 runs each (``--runs 400``), one simulated capture per
run (:func:`hapfid.simulate` on its linear path, from rest).

Per configuration, quantity (ES, ED) and frequency of the 120-point grid 1-1000 rad/s:
``bias`` = |mean(Z_hat) / Z - 1| over the runs in which hapfid trusts the frequency
(complex Z; a frequency counts as trusted where at least ``TRUSTED_SHARE`` of the runs trust
it), the peer's ``peer_bias`` over all runs, and whether the band holds the truth. A
frequency passes the bias condition when ``bias <= max(1 %, peer_bias)``; ``bias_mc_se`` is
the Monte-Carlo error of ``bias`` (the spread over sqrt(runs)), which a reduced run should
read its margin against. Coverage (the stated 95 % band of ES and of ED holds the truth) is
pooled over every trusted (run, frequency) of a display's 8 configurations, per decade
(1-10, 10-100, 100-1000 rad/s); the acceptance asks for [0.90, 0.98]. Truth is
``zoh(w) Z_held(w)`` as in ``estimator_peer``; the peer is its ``peer_impedance``.
"""

from __future__ import annotations

import argparse
import itertools
from pathlib import Path

import numpy as np
from scipy import optimize, signal

import hapfid
from hapfid.estimate import estimate_impedance, zoh_response
from hapfid.theory.stability import closed_loop_poles

from ._common import output_dir, write_csv
from .estimator_peer import peer_impedance

T = 0.001
GRID = np.geomspace(1.0, 1000.0, 120)
#: Closed-loop damping ratios of the family's displays.
ZETAS = (0.03, 0.05, 0.1, 0.2, 0.3, 0.5)
#: Sweeps: (scipy.signal.chirp method, duration in s).
SWEEPS = (("linear", 60.0), ("linear", 20.0), ("logarithmic", 60.0), ("logarithmic", 20.0))
#: Position noise in m: none, and the encoder's q / sqrt(12) (decision 0132).
NOISES = (0.0, 6.98e-6)
F_START_HZ, F_STOP_HZ = 0.2, 30.0
DECADES = ((1.0, 10.0), (10.0, 100.0), (100.0, 1000.0))
#: A frequency is one of a configuration's trusted ones where this share of runs trusts it.
TRUSTED_SHARE = 0.1


def display(zeta: float, noise_m: float = 0.0, name: str | None = None) -> hapfid.Scene:
    """The family's display whose closed-loop resonance has damping ratio ``zeta``."""
    # zeta rises with B (0.008 at 0.1 N s/m) up to about 0.58 at B = 3 N s/m, where the pair
    # meets the filter's pole
    B = optimize.brentq(lambda B: resonance(_scene(B, 0.0))[0] - zeta, 0.1, 2.5, xtol=1e-6)
    return _scene(B, noise_m, name or f"zeta_{zeta:g}")


def _scene(B: float, noise_m: float, name: str = "family") -> hapfid.Scene:
    effects = {"sampling": {}, "velocity_filter": {"cutoff_rad_s": 60.0},
               "delay": {"delay_s": 0.008}}
    if noise_m:
        effects["noise"] = {"std_m": noise_m}
    return hapfid.Scene.from_dict({
        "name": name,
        "device": {"mass_kg": 0.15, "damping_Ns_per_m": 0.2},
        "environment": {"type": "spring_damper", "stiffness_N_per_m": 30.0,
                        "damping_Ns_per_m": B},
        "render": {"sample_period_s": T},
        "effects": effects,
        "band": {"omega_min_rad_s": 1.0, "omega_max_rad_s": 1000.0},
    })


def resonance(scene: hapfid.Scene) -> tuple[float, float]:
    """(damping ratio, natural frequency rad/s) of the oscillatory closed-loop pole pair of
    lowest frequency."""
    s = np.log(closed_loop_poles(scene).astype(complex)) / scene.sample_period_s
    s = s[s.imag > 1e-9]
    pick = s[np.argmin(np.abs(s))]
    return float(-pick.real / abs(pick)), float(abs(pick))


def sweep_force(method: str, duration_s: float, seed: int) -> np.ndarray:
    """A 0.2-30 Hz chirp of 1 N peak, its initial phase drawn from ``seed``."""
    phase = float(np.random.default_rng(seed).uniform(0.0, 360.0))
    t = np.arange(int(round(duration_s / T))) * T
    return signal.chirp(t, F_START_HZ, duration_s, F_STOP_HZ, method=method, phi=phase)


def run_configuration(scene: hapfid.Scene, method: str, duration_s: float, runs: int,
                      grid: np.ndarray = GRID) -> dict[str, np.ndarray]:
    """Per run and frequency: hapfid's Z, its ES/ED coverage and trust; the peer's Z."""
    held = hapfid.closed_loop_impedance(scene, grid, "hybrid", human_force="held")
    truth_Z = held * zoh_response(grid, T)
    truth = hapfid.effective_impedances(truth_Z, grid).values
    out = {k: [] for k in ("Z", "peer", "trusted", "cov_ES", "cov_ED")}
    for run in range(runs):
        seed = 20_000 + run
        data = hapfid.simulate(scene, force=sweep_force(method, duration_s, seed), seed=seed).data
        r = estimate_impedance(data, omega=grid, band_rad_s=(1.0, 1000.0))
        out["Z"].append(r.Z)
        out["peer"].append(peer_impedance(data, grid))
        out["trusted"].append(r.trusted)
        for q in ("ES", "ED"):
            lo, hi = r.band(q)
            out[f"cov_{q}"].append((truth[q] >= lo) & (truth[q] <= hi))
    arrays = {k: np.array(v) for k, v in out.items()}
    arrays["truth"] = truth_Z
    arrays["omega"] = grid
    return arrays


def _bias(Z: np.ndarray, use: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """|mean(Z / truth) - 1| over the runs ``use`` per frequency, and its Monte-Carlo error."""
    n = np.maximum(use.sum(axis=0), 1)
    ratio = np.where(use, Z / truth, 0.0)
    mean = ratio.sum(axis=0) / n
    spread = np.sqrt((np.abs(ratio - mean) ** 2 * use).sum(axis=0) / n)
    return np.abs(mean - 1.0), spread / np.sqrt(n)


def bias_condition(res: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per frequency: trusted (by ``TRUSTED_SHARE`` of the runs), bias, its Monte-Carlo
    error, the peer's bias and the limit ``max(1 %, peer's bias)``."""
    bias, bias_se = _bias(res["Z"], res["trusted"], res["truth"])
    peer_bias, _ = _bias(res["peer"], np.ones_like(res["trusted"]), res["truth"])
    return {"keep": res["trusted"].mean(axis=0) >= TRUSTED_SHARE, "bias": bias,
            "bias_se": bias_se, "peer_bias": peer_bias, "limit": np.maximum(0.01, peer_bias)}


def summarize(config: dict, res: dict[str, np.ndarray]) -> tuple[list[dict], dict]:
    """Rows per frequency and the configuration's summary (the bias condition)."""
    runs, grid = res["Z"].shape[0], res["omega"]
    share = res["trusted"].mean(axis=0)
    c = bias_condition(res)
    keep, bias, bias_se, peer_bias, limit = (c[k] for k in (
        "keep", "bias", "bias_se", "peer_bias", "limit"))
    rows = [{**config, "omega_rad_s": round(float(grid[i]), 4),
             "trusted_share": float(share[i]), "bias": float(bias[i]),
             "bias_mc_se": float(bias_se[i]), "peer_bias": float(peer_bias[i]),
             "coverage_ES": float(res["cov_ES"][:, i][res["trusted"][:, i]].mean()),
             "coverage_ED": float(res["cov_ED"][:, i][res["trusted"][:, i]].mean())}
            for i in np.flatnonzero(keep)]
    excess = np.where(keep, bias - limit, -np.inf)
    worst = int(np.argmax(excess))
    summary = {**config, "runs": runs, "trusted_frequencies": int(keep.sum()),
               "trusted_share_mean": float(share.mean()),
               "bias_fails": int(np.sum(excess > 0)),
               "bias_fails_beyond_2_mc_se": int(np.sum(excess > 2.0 * bias_se)),
               "worst_omega_rad_s": round(float(grid[worst]), 4),
               "worst_bias": float(bias[worst]), "worst_bias_mc_se": float(bias_se[worst]),
               "worst_limit": float(limit[worst])}
    return rows, summary


def coverage_table(name: str, results: list[dict[str, np.ndarray]]) -> list[dict]:
    """Coverage pooled over a display's configurations, per decade and quantity."""
    rows, grid = [], results[0]["omega"]
    for lo, hi in DECADES:
        cols = (grid >= lo) & ((grid < hi) | (hi >= grid[-1]))
        for q in ("ES", "ED"):
            hits = np.concatenate([r[f"cov_{q}"][:, cols][r["trusted"][:, cols]]
                                   for r in results])
            rows.append({"display": name, "decade_rad_s": f"{lo:g}-{hi:g}", "quantity": q,
                         "points": int(hits.size),
                         "coverage": float(hits.mean()) if hits.size else float("nan")})
    return rows


def run(runs: int, zetas: tuple[float, ...]) -> tuple[list[dict], list[dict], list[dict]]:
    rows, summary, coverage = [], [], []
    for zeta in zetas:
        results = []
        for (method, duration), noise in itertools.product(SWEEPS, NOISES):
            scene = display(zeta, noise)
            actual, wn = resonance(scene)
            config = {"display": f"zeta_{zeta:g}", "zeta": round(actual, 4),
                      "omega_n_rad_s": round(wn, 3), "sweep": method, "duration_s": duration,
                      "noise_m": noise}
            res = run_configuration(scene, method, duration, runs)
            results.append(res)
            r, s = summarize(config, res)
            rows += r
            summary.append(s)
            print({k: (round(v, 5) if isinstance(v, float) else v) for k, v in s.items()},
                  flush=True)
        coverage += coverage_table(f"zeta_{zeta:g}", results)
    return rows, summary, coverage


def main(argv: list[str] | None = None) -> Path:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=400)
    parser.add_argument("--zetas", type=float, nargs="*", default=list(ZETAS))
    parser.add_argument("--tag", default="", help="write sweep_family_{tag}*.csv")
    args = parser.parse_args(argv)
    rows, summary, coverage = run(args.runs, tuple(args.zetas))
    out = output_dir()
    suffix = f"_{args.tag}" if args.tag else ""
    write_csv(out / f"sweep_family{suffix}.csv", rows)
    write_csv(out / f"sweep_family{suffix}_coverage.csv", coverage)
    for row in coverage:
        print(row)
    return write_csv(out / f"sweep_family{suffix}_summary.csv", summary)


if __name__ == "__main__":
    main()
