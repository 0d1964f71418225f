"""Near-boundary displays and their 50-digit reference poles (tests and the precision benchmark).

The reference is independent of :mod:`hapfid.theory.stability`: the device from the matrix
exponential of its augmented state (``mpmath.expm``, not the closed forms the library uses),
the backward difference, the low-pass ``(1 - a) / (1 - a z^-1)`` and the delay written out
here, the characteristic polynomial ``Gd Vd + Gn z^-k (K Vd + B Vn)`` multiplied out at 50
digits and its roots by :func:`mpmath.polyroots` (the companion matrix's eigenvalues).

Two families (decision 0150):

* **collapse**: the issue's display (m 0.1 kg, b 0.1, K 50, B 1) with and without a 125 rad/s
  filter and a delay of 0, 8 or 56 samples, at T from 1 ns to 10 ms (the poles tend to
  ``z = 1`` as ``T -> 0``; degree up to 60);
* **edge**: displays whose stiffness is bisected (with hapfid's own verdict) to the stability
  boundary within 1e-12, both sides kept, at T from 1 ns to 10 ms; and the issue's stiff
  display (m 0.05, b 0.02, K 2000, no filter, two samples of delay) near T = 4 us.
"""

from __future__ import annotations

import math
import re
import warnings
from dataclasses import asdict, dataclass, replace

import hapfid

DIGITS = 50


@dataclass(frozen=True)
class Case:
    """One display: device, virtual environment, sample period, filter and delay (samples)."""

    name: str
    m: float = 0.1
    b: float = 0.1
    K: float = 50.0
    B: float = 1.0
    T: float = 1e-3
    cutoff_rad_s: float | None = None
    delay_samples: int = 0

    def scene(self) -> hapfid.Scene:
        effects: dict = {"sampling": {}, "delay": {"delay_s": self.delay_samples * self.T}}
        if self.cutoff_rad_s is not None:
            effects["velocity_filter"] = {"cutoff_rad_s": self.cutoff_rad_s}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return hapfid.Scene.from_dict({
                "name": re.sub(r"[^A-Za-z0-9_.-]+", "_", self.name).strip("_")[:100],
                "device": {"mass_kg": self.m, "damping_Ns_per_m": self.b},
                "environment": {"type": "spring_damper", "stiffness_N_per_m": self.K,
                                "damping_Ns_per_m": self.B},
                "render": {"sample_period_s": self.T},
                "effects": effects,
            })

    def row(self) -> dict:
        return asdict(self)


def _poly_mul(p: list, q: list) -> list:
    out = [0] * (len(p) + len(q) - 1)
    for i, a in enumerate(p):
        for j, c in enumerate(q):
            out[i + j] += a * c
    return out


def _poly_add(p: list, q: list) -> list:
    n = max(len(p), len(q))
    return [(p[i] if i < len(p) else 0) + (q[i] if i < len(q) else 0) for i in range(n)]


def reference_device(m: float, b: float, T: float) -> tuple[list, list]:
    """``(gn, gd)``, held force -> sampled position, from ``mpmath.expm`` (at the context's
    precision): the augmented state ``(x, v, F)`` over one sample."""
    import mpmath as mp

    m, b, T = mp.mpf(m), mp.mpf(b), mp.mpf(T)
    aug = mp.matrix([[0, 1, 0], [0, -b / m, 1 / m], [0, 0, 0]])
    phi = mp.expm(aug * T)
    a00, a01, a10, a11 = phi[0, 0], phi[0, 1], phi[1, 0], phi[1, 1]
    b0, b1 = phi[0, 2], phi[1, 2]
    return [mp.mpf(0), b0, a01 * b1 - a11 * b0], [mp.mpf(1), -(a00 + a11), a00 * a11 - a01 * a10]


def reference_polynomial(case: Case) -> list:
    """``den`` in powers of ``z^-1`` at :data:`DIGITS` digits, built independently."""
    import mpmath as mp

    with mp.workdps(DIGITS + 20):
        T = mp.mpf(case.T)
        gn, gd = reference_device(case.m, case.b, case.T)
        vn, vd = [1 / T, -1 / T], [mp.mpf(1)]
        if case.cutoff_rad_s is not None:
            a = mp.exp(-mp.mpf(case.cutoff_rad_s) * T)
            vn, vd = [x * (1 - a) for x in vn], [mp.mpf(1), -a]
        delay = [mp.mpf(0)] * case.delay_samples + [mp.mpf(1)]
        law = _poly_add([mp.mpf(case.K) * x for x in vd], [mp.mpf(case.B) * x for x in vn])
        den = _poly_add(_poly_mul(gd, vd), _poly_mul(_poly_mul(gn, delay), law))
        while den and den[-1] == 0:
            den.pop()
        return [x / den[0] for x in den]


def reference_poles(case: Case) -> list:
    """The closed-loop poles at :data:`DIGITS` digits (mpmath polyroots)."""
    import mpmath as mp

    den = reference_polynomial(case)
    with mp.workdps(DIGITS + 20):
        return mp.polyroots(den[::-1], maxsteps=2000, extraprec=16 * DIGITS, asc=True)


def reference_gap(case: Case) -> float:
    """``max |z| - 1`` of the reference poles (a float, accurate to many digits)."""
    import mpmath as mp

    with mp.workdps(DIGITS + 20):
        return float(max(abs(z) for z in reference_poles(case)) - 1)


def collapse_cases(periods: tuple[float, ...] = (1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3,
                                                 1e-2),
                   delays: tuple[int, ...] = (0, 8, 56)) -> list[Case]:
    out = []
    for T in periods:
        for cutoff in (None, 125.0):
            for k in delays:
                out.append(Case(f"collapse T={T:g} w0={cutoff} k={k}", T=T, cutoff_rad_s=cutoff,
                                delay_samples=k))
    return out


def _edge_bracket(case: Case, rel: float = 1e-12) -> tuple[Case, Case] | None:
    """The stiffness bisected (hapfid's verdict) to the boundary: (proved stable, unstable)."""
    from hapfid.theory.stability import stability_verdict

    lo = case.K
    if stability_verdict(case.scene()) != "stable":
        return None
    hi = lo * 2
    while stability_verdict(replace(case, K=hi).scene()) == "stable":
        lo, hi = hi, hi * 2
        if hi > 1e15:
            return None
    while hi / lo - 1 > rel:
        mid = math.sqrt(lo * hi)
        verdict = stability_verdict(replace(case, K=mid).scene())
        if verdict == "undecided":
            break
        lo, hi = (mid, hi) if verdict == "stable" else (lo, mid)
    return replace(case, name=case.name + " (K below)", K=lo), \
        replace(case, name=case.name + " (K above)", K=hi)


def edge_cases(periods: tuple[float, ...] = (1e-9, 1e-7, 1e-5, 1e-3, 1e-2)) -> list[Case]:
    out = []
    for T in periods:
        for cutoff, k in ((None, 0), (1000.0, 2), (None, 56)):
            base = Case(f"edge T={T:g} w0={cutoff} k={k}", K=1.0, T=T, cutoff_rad_s=cutoff,
                        delay_samples=k)
            bracket = _edge_bracket(base)
            if bracket is not None:
                out.extend(bracket)
    return out


#: The issue's stiff display without a filter: its longest stable period is ~4.0000028 us.
STIFF = Case("stiff m=0.05 b=0.02 K=2000 k=2", m=0.05, b=0.02, K=2000.0, B=0.0, T=4e-6,
             delay_samples=2)
#: The issue's display at T = 1 ns: every pole at 1 - 5.5e-9.
NANOSECOND = Case("issue T=1ns", T=1e-9)
