"""Stability verdicts at the unit circle: the whole near-boundary suite against 50-digit poles.

Run: ``.venv/bin/python -m benchmarks.stability_precision`` (about 10-20 minutes: the 50-digit
reference roots of degree-59 polynomials take seconds each). Writes
``results/benchmarks/stability_precision.csv`` (one row per display: its verdict, the time it
took, the margin-search batch verdict, ``max |z| - 1`` against the reference's) and
``stability_precision_margins.csv`` (the margin searches, each edge checked by the reference
on both sides, and their times); ``HAPFID_BENCHMARK_SNAPSHOT=1`` copies both into
``docs/data/benchmarks/``. The suite is described in ``benchmarks/_stability_suite.py`` and
decision 0150; ``tests/test_stability_precision.py`` runs a slice of it.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import replace

import hapfid
from hapfid.theory import _certified as cert
from hapfid.theory import stability

from ._common import ROOT, write_csv
from ._stability_suite import NANOSECOND, STIFF, Case, collapse_cases, edge_cases, reference_gap


def _verdict_row(case: Case) -> dict:
    scene = case.scene()
    start = time.perf_counter()
    verdict = stability.stability_verdict(scene)
    seconds = time.perf_counter() - start
    report = stability.stability_report(scene, margins=False)
    start = time.perf_counter()
    batch = cert.NAMES[int(stability._stable_batch([stability._Loop(scene)], case.K,
                                                   case.B)[0])]
    batch_seconds = time.perf_counter() - start
    gap = reference_gap(case)
    reference = "stable" if gap < 0 else "unstable"
    ours = report.max_pole_modulus_minus_one
    return {**case.row(), "degree": len(report.poles), "verdict": verdict,
            "batch_verdict": batch, "reference_verdict": reference,
            "agree": verdict == reference and batch == reference,
            "gap": ours, "reference_gap": gap,
            "gap_rel_error": abs(ours - gap) / abs(gap) if gap else float("nan"),
            "verdict_s": seconds, "batch_verdict_s": batch_seconds}


def _margin_rows() -> list[dict]:
    rows = []
    scenes = [STIFF, replace(STIFF, name="stiff T=4us B=0 no delay", delay_samples=0),
              Case("damper-like T=1ms w0=1000", K=200.0, B=0.5, T=1e-3, cutoff_rad_s=1000.0),
              NANOSECOND]
    for case in scenes:
        scene = case.scene()
        start = time.perf_counter()
        edge = stability.longest_sample_period_s(scene)
        seconds = time.perf_counter() - start
        inside = reference_gap(replace(case, T=edge)) < 0
        outside = reference_gap(replace(case, T=edge * (1 + 1e-9))) > 0 \
            if edge < case.T * 999 else None
        rows.append({"case": case.name, "margin": "longest_sample_period_s", "value": edge,
                     "samples": "", "stopped": "edge" if outside is not None else "grid end",
                     "reference_inside_stable": inside,
                     "reference_beyond_unstable": outside, "seconds": seconds})
        start = time.perf_counter()
        search = stability.delay_search(scene)
        seconds = time.perf_counter() - start
        inside = reference_gap(replace(case, delay_samples=search.samples)) < 0 \
            if search.samples is not None else None
        beyond = reference_gap(replace(case, delay_samples=search.samples + 1)) > 0 \
            if search.samples is not None and search.stopped == "edge" else None
        rows.append({"case": case.name, "margin": "largest_delay_s", "value": search.seconds,
                     "samples": search.samples, "stopped": search.stopped,
                     "reference_inside_stable": inside, "reference_beyond_unstable": beyond,
                     "seconds": seconds})
    fig4b = hapfid.load_scene(ROOT / "config" / "scenes" / "fig04b_damper_delay.yaml")
    start = time.perf_counter()
    search = stability.delay_search(fig4b)
    rows.append({"case": "fig04b_damper_delay", "margin": "largest_delay_s",
                 "value": search.seconds, "samples": search.samples, "stopped": search.stopped,
                 "reference_inside_stable": "", "reference_beyond_unstable": "",
                 "seconds": time.perf_counter() - start})
    return rows


def main() -> list[dict]:
    """Measure and write the CSVs; return the verdict rows."""
    warnings.simplefilter("ignore")
    stability.stability_verdict(NANOSECOND.scene())  # warm the imports (mpmath, scipy)
    cases = collapse_cases() + edge_cases() + [STIFF]
    rows = []
    for case in cases:
        rows.append(_verdict_row(case))
        r = rows[-1]
        print(f"{case.name:48s} {r['verdict']:9s} ref {r['reference_verdict']:9s} "
              f"gap {r['gap']:+.4e} (rel err {r['gap_rel_error']:.1e}) {r['verdict_s']:.3f} s")
    out = ROOT / "results" / "benchmarks"
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "stability_precision.csv", rows)
    margins = _margin_rows()
    write_csv(out / "stability_precision_margins.csv", margins)
    for m in margins:
        print(m)
    bad = [r["name"] for r in rows if not r["agree"]]
    print(f"{len(rows)} displays, {len(rows) - len(bad)} agree with the reference; slowest "
          f"verdict {max(r['verdict_s'] for r in rows):.2f} s; disagreeing: {bad}")
    return rows


if __name__ == "__main__":
    main()
