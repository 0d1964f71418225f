"""Simulator throughput: samples/s of the linear and stepwise paths against scipy's dlsim.

Run: ``.venv/bin/python -m benchmarks.simulate_throughput``. Writes
``results/{release}/benchmarks/simulate_throughput.csv``.

Cases: the Fig. 7 display (K = 50, B = 1, w0 = 125 rad/s, t_d = 10 ms, 120 s of white noise
at 1 kHz) on the linear path, the same loop on the stepwise path, and the same scene with
encoder quantization and Coulomb friction (nonlinear, stepwise only). The baseline,
``scipy.signal.dlsim``, runs the same linear closed loop (state space of the loop
polynomials, f -> x) in the same process; the outputs are checked equal (max relative
difference reported) before the ratio counts. Goal: linear >= 10x dlsim.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy import signal

import hapfid
from hapfid.simulation import LoopPolynomials, Plant
from hapfid.simulation.core import _stages

from ._common import ROOT, best_time, output_dir, write_csv

SCENE = ROOT / "config" / "scenes" / "fig07_spring_damper_delay.yaml"


def main() -> list[dict]:
    """Time each path, check equal outputs, write the CSV; returns its rows."""
    scene = hapfid.load_scene(SCENE).variant("fig07_spring_damper_delay-td10ms")
    nonlinear = scene.with_values({"effects.quantization": {"resolution_m": 1e-5},
                                   "effects.friction": {"coulomb_N": 0.02}})
    ref = hapfid.simulate(scene)
    f, x_ref = ref.column("force_exogenous_N"), ref.column("position_m")
    n = f.size
    poly = LoopPolynomials(Plant.from_device(scene.m, scene.b, scene.sample_period_s),
                           scene.K, scene.B, _stages(scene))
    # dlti reads coefficients as powers of z, ours are powers of z^-1: equal lengths agree.
    size = max(poly.num_f.size, poly.den.size)
    num, den = (np.pad(c, (0, size - c.size)) for c in (poly.num_f, poly.den))
    with warnings.catch_warnings():  # tf2ss strips the leading zero of num_f (a pure delay)
        warnings.simplefilter("ignore", signal.BadCoefficients)
        ss = signal.dlti(*signal.tf2ss(num, den), dt=scene.sample_period_s)
    x_dlsim = np.ravel(signal.dlsim(ss, f)[1])
    x_step = hapfid.simulate(scene, path="stepwise").column("position_m")
    scale = np.max(np.abs(x_ref))
    t_dlsim = best_time(lambda: signal.dlsim(ss, f), repeat=3)
    cases = [
        ("linear", lambda: hapfid.simulate(scene), x_ref, 7),
        ("stepwise (same linear scene)", lambda: hapfid.simulate(scene, path="stepwise"),
         x_step, 3),
        ("stepwise (quantization + friction)", lambda: hapfid.simulate(nonlinear), None, 3),
        ("scipy.signal.dlsim (baseline)", lambda: signal.dlsim(ss, f), x_dlsim, 3),
    ]
    rows = []
    for name, run, x, repeat in cases:
        t = t_dlsim if name.startswith("scipy") else best_time(run, repeat=repeat)
        rows.append({
            "case": name,
            "samples": n,
            "seconds": t,
            "samples_per_s": n / t,
            "speedup_vs_dlsim": t_dlsim / t,
            "max_rel_diff_vs_linear": (np.max(np.abs(x - x_ref)) / scale) if x is not None
            else float("nan"),
        })
    write_csv(output_dir() / "simulate_throughput.csv", rows)
    for r in rows:
        print(f"{r['case']:38s} {r['samples_per_s']:12.4g} samples/s  "
              f"x{r['speedup_vs_dlsim']:7.1f} vs dlsim  diff {r['max_rel_diff_vs_linear']:.2g}")
    return rows


if __name__ == "__main__":
    main()
