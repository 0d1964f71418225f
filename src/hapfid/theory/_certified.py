"""Stability verdicts that know their precision (decision 0150).

A verdict on a loop polynomial is one of :data:`STABLE`, :data:`UNSTABLE` or :data:`UNDECIDED`,
reached in up to two stages:

1. **Double precision with a bound.** The roots (eigenvalues of the balanced companion
   matrix) or the Schur-Cohn step-down, each with a first-order bound on its rounding: the
   coefficients carry ``eta = 16 (n + 4) u`` of their term magnitudes ``M`` (``u = 2^-53``),
   which moves a simple root by ``eta sum_j M_j |z|^(n-j) / |P'(z)|``; the step-down
   carries its running error. A root is decided only when its distance to the unit circle
   exceeds :data:`SAFETY` times that bound and the bound is small against its distance to the
   other roots (a cluster, where first order fails, is never decided here).
2. **Extended precision, rigorous.** Undecided rows are rebuilt from the scene's parameters at
   192, 384 then 768 bits (:mod:`mpmath`; the effects' and the device's own
   ``coefficients_mp`` / :func:`~hapfid.simulation.plant.zoh_transfer_mp`), every root is
   polished by Weierstrass (Durand-Kerner) steps from starting points found in the
   delta-operator form ``z = 1 + Delta`` (where the roots of a fast-sampled display do not
   collapse onto ``z = 1``), and Smith's theorem bounds them: the disks of radius
   ``n |P(z_i)| / |a_0 prod_j (z_i - z_j)|`` (with the polynomial's own rounding added to
   ``|P(z_i)|``) contain every root, a connected group of ``m`` disks exactly ``m``. The verdict
   is decided when every group lies inside the circle (stable) or one lies outside (unstable);
   otherwise the next precision is tried, and after the last the verdict is UNDECIDED (a
   marginal display: a root on the circle, as a frictionless free mass has).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

__all__ = ["NAMES", "PRECISIONS", "SAFETY", "STABLE", "UNDECIDED", "UNSTABLE", "Budget",
           "certify", "companion_roots", "deflate", "precise", "precise_code", "root_codes",
           "schur_codes", "schur_interval", "trim"]

STABLE, UNSTABLE, UNDECIDED = 1, 0, -1
NAMES = {STABLE: "stable", UNSTABLE: "unstable", UNDECIDED: "undecided"}

_U = 2.0 ** -53
#: How far beyond its first-order rounding bound a double-precision verdict must lie.
SAFETY = 10.0
#: Bits of the extended-precision ladder.
PRECISIONS = (192, 384, 768)


def _eta(n: int) -> float:
    return 16.0 * (n + 4) * _U


def deflate(den: np.ndarray, mag: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows flagged by ``rows`` divided by ``(1 - z^-1)`` (the damper's drift mode)."""
    if not np.any(rows):
        return den, mag
    q = np.pad(np.cumsum(den, axis=1)[:, :-1], ((0, 0), (0, 1)))
    qm = np.pad(np.cumsum(mag, axis=1)[:, :-1], ((0, 0), (0, 1)))
    sel = np.asarray(rows)[:, None]
    return np.where(sel, q, den), np.where(sel, qm, mag)


def trim(den: np.ndarray, mag: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Trailing columns that are zero in every row (roots at ``z = 0``) dropped."""
    nonzero = np.flatnonzero(np.any(den != 0.0, axis=0))
    last = nonzero[-1] + 1 if nonzero.size else 1
    return den[:, :last], mag[:, :last]


def companion_roots(den: np.ndarray) -> np.ndarray:
    """Roots in ``z`` of rows in powers of ``z^-1`` (eigenvalues of the companion matrix)."""
    degree = den.shape[1] - 1
    if degree == 0:
        return np.zeros((den.shape[0], 0), dtype=complex)
    companion = np.zeros((den.shape[0], degree, degree))
    companion[:, 0, :] = -den[:, 1:] / den[:, :1]
    if degree > 1:
        companion[:, np.arange(1, degree), np.arange(degree - 1)] = 1.0
    return np.linalg.eigvals(companion)


def root_codes(den: np.ndarray, mag: np.ndarray, roots: np.ndarray) -> np.ndarray:
    """Per-row verdict from double roots and their first-order bound (UNDECIDED: not sure)."""
    rows, n = roots.shape
    if n == 0:
        return np.full(rows, STABLE)
    r = np.abs(roots)
    diff = np.abs(roots[:, :, None] - roots[:, None, :])
    idx = np.arange(n)
    diff[:, idx, idx] = 1.0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # sum_j M_j |z|^(n-j) and |P'(z)| = |a_0| prod_{l != i} |z_i - z_l|
        powers = r[:, :, None] ** np.arange(n, -1, -1)[None, None, :]
        size = np.einsum("rij,rj->ri", powers, mag[:, : n + 1])
        slope = np.abs(den[:, :1]) * np.prod(diff, axis=2)
        bound = SAFETY * _eta(n) * size / slope
        diff[:, idx, idx] = np.inf
        nearest = diff.min(axis=2)
        valid = np.isfinite(bound) & (bound < 0.25 * nearest)
        inside = valid & (r + bound < 1.0)
        outside = valid & (r - bound > 1.0)
    codes = np.full(rows, UNDECIDED)
    codes[inside.all(axis=1)] = STABLE
    codes[outside.any(axis=1)] = UNSTABLE
    return codes


def _schur(a: np.ndarray) -> np.ndarray:
    """The plain Schur-Cohn (Jury) step-down: whether every root of each row is in |z| < 1."""
    a = a.copy()
    ok = np.ones(a.shape[0], dtype=bool)
    for n in range(a.shape[1] - 1, 0, -1):
        k = a[:, n] / a[:, 0]
        ok &= np.abs(k) < 1.0
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            a = (a[:, :n] - k[:, None] * a[:, n:0:-1]) / (1.0 - k * k)[:, None]
        a[~ok] = 1.0  # finished rows: keep the arithmetic finite
    return ok


#: The double-precision Schur-Cohn verdict is taken on the circle of radius 1 - RADIUS_MARGIN.
RADIUS_MARGIN = 1e-8


def schur_codes(den: np.ndarray, mag: np.ndarray) -> np.ndarray:
    """Schur-Cohn verdicts per row that hold against rounding, without the roots.

    With ``k = a_n / a_0`` the polynomial is stable iff ``|k| < 1`` and
    ``(a_i - k a_{n-i}) / (1 - k^2)`` of degree ``n - 1`` is (O(n^2) per row). A row is
    STABLE when the step-down finds every root inside the smaller circle ``|z| < 1 - 1e-8``
    (coefficients ``a_j r^-j``) for the polynomial and for two perturbations of it by its
    coefficients' rounding (``+-eta M_j``, alternating and seeded signs: a cluster that
    rounding can move across the circle moves a root out in one of them); UNDECIDED
    otherwise: an unstable verdict is left to the roots' bound (:func:`root_codes`), because
    perturbing a cluster at the circle pushes one of its roots out whatever the truth.
    The step-down's own rounding (at most ~1e-10 in ``|z|`` on the near-boundary suite) stays
    inside the margin.
    """
    den = np.asarray(den, dtype=float)
    rows, width = den.shape
    powers = np.arange(width)
    noise = _eta(width - 1) * np.abs(mag)
    signs = np.random.default_rng(0).choice([-1.0, 1.0], size=width)
    variants = [den, den + noise * (-1.0) ** powers, den + noise * signs]
    inner = np.ones(rows, dtype=bool)
    scale = (1.0 - RADIUS_MARGIN) ** -powers
    for poly in variants:
        inner &= _schur(poly * scale)
    return np.where(inner, STABLE, UNDECIDED)


# --- extended precision --------------------------------------------------------------------
def _mp():
    import mpmath

    return mpmath.mp


def _starts(c: list, mp) -> np.ndarray:
    """Starting roots: near ``z = 1`` from the delta-operator form, elsewhere from ``z``.

    ``P(1 + Delta)`` (a Taylor shift at the working precision, rounded to double) keeps the
    roots of a fast-sampled display apart where the powers of ``z`` collapse them onto 1; its
    roots far from 1 are ill-conditioned there, so those come from the ``z`` form.
    """
    n = len(c) - 1
    q = list(c)
    for i in range(n):  # Taylor shift by 1 (repeated synthetic division)
        for j in range(1, n - i + 1):
            q[j] += q[j - 1]

    def roots(coeffs: list) -> np.ndarray:
        x = np.array([complex(v) for v in coeffs])
        x = x / np.abs(x).max()
        nz = np.flatnonzero(x != 0)
        inner = np.roots(x[: nz[-1] + 1]) if nz[-1] > 0 else np.zeros(0, dtype=complex)
        return np.r_[inner, np.zeros(n - inner.size, dtype=complex)]  # exact zero tail

    near = roots(q)
    near = near[np.abs(near) < 0.1]
    far = roots(c)
    far = far[np.argsort(-np.abs(far - 1.0), kind="stable")][: n - near.size]
    return np.r_[1.0 + near, far]


Result = tuple[int, np.ndarray, float, float | None]


def certify(c: list, mag: list, mp, steps: int = 200) -> Result:
    """Roots of ``sum_j c_j z^(n-j)`` (mpf, at ``mp``'s precision) bounded by Smith's theorem.

    Returns the verdict (UNDECIDED if the disks straddle the circle), the roots (complex
    doubles), ``max |z|`` and ``max |z| - 1`` (floats; the latter None without roots).
    """
    n = len(c) - 1
    if n == 0:
        return STABLE, np.zeros(0, dtype=complex), 0.0, None
    lead = c[0]
    starts = _starts(c, mp)
    z = [mp.mpc(complex(s)) for s in starts]
    # distinct starting points (Weierstrass steps need them)
    for i in range(n):
        for j in range(i):
            if abs(z[i] - z[j]) < mp.mpf(2) ** (-40) * (1 + abs(z[i])):
                z[i] = z[i] + mp.mpc(0, 1) * mp.mpf(2) ** (-30) * (i + 1)
    tol = mp.mpf(2) ** (-mp.prec + 12)

    def value(x):
        acc = mp.mpc(0)
        for coef in c:
            acc = acc * x + coef
        return acc

    previous = mp.inf
    for step in range(steps):
        biggest = mp.mpf(0)
        new = []
        for i in range(n):
            denom = lead
            for j in range(n):
                if j != i:
                    denom *= z[i] - z[j]
            w = value(z[i]) / denom if denom != 0 else mp.mpc(0)
            new.append(z[i] - w)
            biggest = max(biggest, abs(w) / (1 + abs(z[i])))
        z = new
        # converged, or stalled at the rounding noise of a close pair (Smith bounds it)
        if biggest < tol or (step >= 3 and biggest > previous / 4):
            break
        previous = biggest
    # Smith's theorem, with the coefficients' own rounding (their term magnitudes ``mag``).
    gamma = mp.mpf(8 * (n + 64)) * mp.mpf(2) ** (-mp.prec)
    radii = []
    for i in range(n):
        denom = abs(lead)
        for j in range(n):
            if j != i:
                denom *= abs(z[i] - z[j])
        r_abs = abs(z[i])
        size = mp.mpf(0)
        for m_j in mag:
            size = size * r_abs + m_j
        err = abs(value(z[i])) + gamma * size
        radii.append(n * err / denom * (1 + gamma) if denom != 0 else mp.inf)
    groups = _groups(z, radii, mp)
    code = STABLE
    for group in groups:
        inside = all(abs(z[i]) + radii[i] < 1 for i in group)
        outside = all(abs(z[i]) - radii[i] > 1 for i in group)
        if outside:
            code = UNSTABLE
            break
        if not inside:
            code = UNDECIDED
    top = max(abs(x) for x in z)
    return code, np.array([complex(x) for x in z]), float(top), float(top - 1)


def schur_interval(c: list, mag: list, mp) -> int:
    """The Schur-Cohn step-down in interval arithmetic (:data:`mpmath.iv`), rigorous.

    The coefficients enter as intervals of their rounding (``gamma mag``); a step whose
    ``|k|`` interval contains 1 leaves the verdict UNDECIDED at this precision.
    """
    from mpmath import iv

    n = len(c) - 1
    gamma = mp.mpf(8 * (n + 64)) * mp.mpf(2) ** (-mp.prec)
    saved = iv.prec
    iv.prec = mp.prec
    try:
        a = [iv.mpf([x - gamma * m, x + gamma * m]) for x, m in zip(c, mag, strict=True)]
        for deg in range(n, 0, -1):
            k = a[deg] / a[0]
            size = abs(k)
            if size.b < 1:
                d = 1 - k * k
                a = [(a[i] - k * a[deg - i]) / d for i in range(deg)]
            elif size.a > 1:
                return UNSTABLE
            else:
                return UNDECIDED
        return STABLE
    finally:
        iv.prec = saved


def _groups(z: list, radii: list, mp) -> list[list[int]]:
    """Connected groups of overlapping disks (union-find)."""
    n = len(z)
    parent = list(range(n))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i in range(n):
        for j in range(i):
            if abs(z[i] - z[j]) <= radii[i] + radii[j]:
                parent[find(i)] = find(j)
    out: dict[int, list[int]] = {}
    for i in range(n):
        out.setdefault(find(i), []).append(i)
    return list(out.values())


class Budget:
    """Extended-precision work a search may spend (``sum n^2`` over its polynomials).

    Deterministic: a verdict that would exceed it is UNDECIDED, so a search at a tiny sample
    period (every verdict in extended precision) ends in bounded time and says where.
    """

    def __init__(self, units: float = math.inf):
        self.left = units

    def take(self, n: int) -> bool:
        """Spend the work of one polynomial of degree ``n``; False if it is not left."""
        cost = float((n + 1) ** 2)
        if cost > self.left:
            return False
        self.left -= cost
        return True


def precise_code(build: Callable[[int], tuple[list, list]], budget: Budget | None = None
                 ) -> int:
    """The extended-precision verdict alone (:func:`schur_interval`), up the precision ladder."""
    mp = _mp()
    for prec in PRECISIONS:
        with mp.workprec(prec):
            c, mag = build(prec)
            if budget is not None and not budget.take(len(c) - 1):
                return UNDECIDED
            code = schur_interval(c, mag, mp)
        if code != UNDECIDED:
            return code
    return UNDECIDED


def precise(build: Callable[[int], tuple[list, list]], budget: Budget | None = None
            ) -> Result:
    """The extended-precision verdict and roots of one polynomial, up the precision ladder.

    ``build(prec)`` gives ``(c, mag)``: the polynomial in descending powers of ``z`` (mpf at
    ``prec`` bits, deflated and trimmed as the double row) and its term magnitudes.
    """
    mp = _mp()
    result: Result = (UNDECIDED, np.zeros(0, dtype=complex), math.nan, None)
    for prec in PRECISIONS:
        with mp.workprec(prec):
            c, mag = build(prec)
            if budget is not None and not budget.take(len(c) - 1):
                return (UNDECIDED,) + result[1:]
            result = certify(c, mag, mp)
        if result[0] != UNDECIDED:
            return result
    return result
