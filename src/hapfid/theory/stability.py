"""Exact stability of the sampled-data display, its margins, and the continuous oracle.

The display the simulator runs (paper Fig. 9, :mod:`hapfid.simulation.linear`) is a linear
discrete-time loop: the exact zero-order-hold equivalent of the device ``m s^2 + b s``, the
backward difference ``D(z)``, the discrete low-pass of eq. 23, the delay ``z^-k`` and any other
linear stage. Its characteristic polynomial is the denominator of
:class:`~hapfid.simulation.linear.LoopPolynomials`,

    den(z^-1) = Gd Ld Sd + Gn Ln Sn,

built from the same blocks the simulator filters with, so the verdict here and a simulated
capture cannot disagree about the loop. The display (uncoupled: the human force is an input) is
stable iff every root of ``den`` lies strictly inside the unit circle. Roots are the
eigenvalues of the (balanced) companion matrix, batched over parameter grids, and every verdict
is proved or said undecided (:func:`stability_verdict`, decision 0150): double precision where
its rounding bound leaves no doubt, the loop rebuilt in extended precision where a pole lies
too near the circle for double (as ``T -> 0`` every pole tends to ``z = 1``).

Two details:

* ``den`` is affine in the virtual stiffness and damping, ``den = P0 + K PK + B PB``, so a
  grid of (K, B) costs one batched eigenvalue call (:func:`max_pole_modulus` with arrays);
* without a spring (``K = 0``) ``den`` has the root ``z = 1`` exactly: the free position of a
  damper display integrates its velocity (``x`` drifts, ``v`` does not). That mode is not an
  instability of the rendered impedance ``F / V``; it is divided out, and the verdict is that
  of the velocity loop.

Nonlinear effects (quantization, saturation, friction) enter as the identity: the verdict is
that of the linearized loop. The continuous oracle ``K (T/2 + t_d) < b + B``
(:func:`continuous_oracle`) is the low-frequency limit of the same loop; it is exact only as
``T, t_d -> 0`` and misses, for example, the discrete damping limit ``B T / m`` (a light device
with a stiff damper diverges although the oracle passes it).

Margins (:func:`largest_delay_s`, :func:`longest_sample_period_s`, :func:`lowest_cutoff_rad_s`)
scan the parameter on a grid (one batched Schur-Cohn test with a margin for its rounding: the
verdict without the roots, O(n^2) per polynomial; rows it cannot settle go to the roots, then
to extended precision), take the stable interval that contains the scene's own value (or, if
the scene is unstable, the nearest stable one in the direction searched) and bisect its edge
on proved verdicts, within a bounded extended-precision budget (decisions 0032, 0151).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from ..effects import Delay, Sampling, VelocityFilter
from ..exceptions import SceneError
from ..scene import Scene
from . import _certified as _cert

__all__ = [
    "DelaySearch",
    "OracleVerdict",
    "StabilityReport",
    "closed_loop_poles",
    "continuous_oracle",
    "delay_search",
    "is_stable",
    "largest_delay_s",
    "longest_sample_period_s",
    "lowest_cutoff_rad_s",
    "max_pole_modulus",
    "stability_report",
    "stability_verdict",
]

_BISECT_STEPS = 40
_GRID_MAX_SAMPLES = 200  # default cap of the grid form of largest_delay_s
_MAX_DELAY_SAMPLES = 512  # the longest delay (samples) largest_delay_s searches by default
#: Extended-precision work (sum of squared degrees) one margin search may spend (decision 0151).
_SEARCH_BUDGET = 2.0e5
_PERIOD_FACTOR = 1e3  # longest_sample_period_s searches T / 1000 .. 1000 T


# --- the loop polynomial ---------------------------------------------------------------------
def _require_sampled(scene: Scene) -> None:
    if not scene.has(Sampling.name):
        raise SceneError(
            f"{scene.source}: exact stability is that of the sampled display; add "
            "'sampling: {}' under effects (the continuous oracle needs no sampling: "
            "continuous_oracle)"
        )


def _stages(scene: Scene, *, sample_period_s: float | None = None,
            delay_samples: int | None = None, cutoff_rad_s: float | None = None):
    """The scene's effects by stage, with the delay/filter/period optionally replaced."""
    from ..effects import by_stage

    T = scene.sample_period_s if sample_period_s is None else float(sample_period_s)
    effects = []
    has_delay = False
    has_filter = False
    for e in scene.effects:
        if isinstance(e, Delay):
            has_delay = True
            if delay_samples is not None:
                e = Delay(delay_s=delay_samples * T)
            elif sample_period_s is not None:  # keep the delay in samples when T changes
                e = Delay(delay_s=e.samples(scene.sample_period_s) * T)
        if isinstance(e, VelocityFilter):
            has_filter = True
            if cutoff_rad_s is not None:
                e = VelocityFilter(cutoff_rad_s=float(cutoff_rad_s))
        effects.append(e)
    if delay_samples is not None and not has_delay:
        effects.append(Delay(delay_s=delay_samples * T))
    if cutoff_rad_s is not None and not has_filter:
        effects.append(VelocityFilter(cutoff_rad_s=float(cutoff_rad_s)))
    return T, by_stage(effects)


def _affine_den(scene: Scene, **changes: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(P0, PK, PB)``: ``den = P0 + K PK + B PB`` in powers of ``z^-1`` (one length)."""
    from ..simulation.linear import LoopPolynomials
    from ..simulation.plant import Plant

    T, stages = _stages(scene, **changes)
    plant = _plant(Plant, scene.m, scene.b, T)
    raw = []
    for K, B in ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0)):
        poly = LoopPolynomials(plant, K, B, stages)
        # LoopPolynomials normalizes by den[0] = gd0 ld0 sd0, which does not depend on K, B.
        raw.append(poly.den)
    n = max(p.size for p in raw)
    P0, P1, P2 = (np.pad(p, (0, n - p.size)) for p in raw)
    return P0, P1 - P0, P2 - P0


@functools.lru_cache(maxsize=256)
def _plant(cls: type, m: float, b: float, T: float) -> Any:
    return cls.from_device(m, b, T)


def _roots(den: np.ndarray, deflate: np.ndarray) -> np.ndarray:
    """Double-precision roots in ``z`` of rows in powers of ``z^-1`` (no bound; tests' peer).

    Rows flagged by ``deflate`` are first divided by ``(1 - z^-1)`` (the damper's drift mode).
    """
    den = np.atleast_2d(np.asarray(den, dtype=float))
    den, _ = _cert.trim(*_cert.deflate(den, np.abs(den), np.asarray(deflate)))
    return _cert.companion_roots(den)


class _Loop:
    """One loop family (the scene with its changes): ``den = P0 + K PK + B PB`` for any K, B.

    The double rows are the simulator's own polynomials (:func:`_affine_den`); the extended
    precision ones are rebuilt from the scene's parameters at each precision asked
    (:func:`~hapfid.simulation.linear.loop_polynomials` with ``mp``), the three parts each
    computed directly (not as differences), so none loses its small terms.
    """

    def __init__(self, scene: Scene, **changes: Any):
        self.scene, self.changes = scene, changes
        self.P0, self.PK, self.PB = _affine_den(scene, **changes)
        self._exact: dict[int, tuple[list, list, list]] = {}

    def double(self, K: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The double rows and the magnitudes their rounding is relative to.

        ``PK = P1 - P0`` (and ``PB``) is a difference: its rounding is relative to ``|P0|``,
        not to ``|PK|`` (at T = 1 ns a term of 5e-18 next to 1 is lost), and ``K`` scales it.
        """
        den = self.P0[None, :] + K[:, None] * self.PK[None, :] + B[:, None] * self.PB[None, :]
        a0 = np.abs(self.P0)[None, :]
        mag = (a0 + np.abs(K)[:, None] * (np.abs(self.PK)[None, :] + 2 * a0)
               + np.abs(B)[:, None] * (np.abs(self.PB)[None, :] + 2 * a0))
        return den, mag

    def exact(self, prec: int) -> tuple[list, list, list]:
        if prec not in self._exact:
            from ..simulation.linear import loop_polynomials
            from ..simulation.plant import zoh_transfer_mp

            mp = _cert._mp()
            T, stages = _stages(self.scene, **self.changes)
            gn, gd = zoh_transfer_mp(self.scene.m, self.scene.b, T, mp)
            zero = gd * 0
            parts = [loop_polynomials(gn, g, stages, K, B, T, mp)["den"]
                     for g, K, B in ((gd, 0.0, 0.0), (zero, 1.0, 0.0), (zero, 0.0, 1.0))]
            n = max(p.size for p in parts)
            lead = parts[0][0]
            self._exact[prec] = tuple(
                [x / lead for x in p] + [mp.mpf(0)] * (n - p.size) for p in parts)
        return self._exact[prec]

    def builder(self, K: float, B: float, deflate: bool) -> Callable[[int], tuple[list, list]]:
        def build(prec: int) -> tuple[list, list]:
            mp = _cert._mp()
            P0, PK, PB = self.exact(prec)
            Km, Bm = mp.mpf(float(K)), mp.mpf(float(B))
            c = [p + Km * k + Bm * b for p, k, b in zip(P0, PK, PB, strict=True)]
            mag = [abs(p) + abs(Km) * abs(k) + abs(Bm) * abs(b)
                   for p, k, b in zip(P0, PK, PB, strict=True)]
            if deflate:
                c, mag = list(np.cumsum(np.array(c, dtype=object)))[:-1], \
                    list(np.cumsum(np.array(mag, dtype=object)))[:-1]
            while len(c) > 1 and c[-1] == 0:
                c.pop()
                mag.pop()
            return c, mag

        return build


def _certified_roots(loop: _Loop, K: np.ndarray, B: np.ndarray
                     ) -> tuple[np.ndarray, list[np.ndarray], np.ndarray, np.ndarray]:
    """Verdict codes, roots, ``max |z|`` and ``max |z| - 1`` of rows ``(K, B)`` of ``loop``.

    Double-precision roots where their bound decides the row; the rest in extended precision
    (:mod:`hapfid.theory._certified`).
    """
    K = np.asarray(K, dtype=float)
    B = np.asarray(B, dtype=float)
    den, mag = loop.double(K, B)
    den, mag = _cert.trim(*_cert.deflate(den, mag, K == 0))
    roots = _cert.companion_roots(den)
    codes = _cert.root_codes(den, mag, roots)
    top = np.abs(roots).max(axis=1, initial=0.0)
    gap = top - 1.0
    out = [roots[i] for i in range(roots.shape[0])]
    for i in np.flatnonzero(codes == _cert.UNDECIDED):
        code, z, modulus, distance = _cert.precise(loop.builder(K[i], B[i], K[i] == 0))
        codes[i], out[i] = code, z
        if distance is not None:
            top[i], gap[i] = modulus, distance
    return codes, out, top, gap


def _stable_batch(loops: list[_Loop], K: float, B: float,
                  budget: _cert.Budget | None = None, precise: bool = True,
                  roots: bool = True) -> np.ndarray:
    """Verdict codes, one loop (one row) each: Schur-Cohn with its bound, then the rest precise.

    The margin searches' verdicts (O(n^2) per polynomial). Rows the step-down leaves
    undecided (an unstable one always: it is proved by its roots) go to the roots and their
    bound (``roots``), then to extended precision (``precise``).
    """
    Ks, Bs = np.array([float(K)]), np.array([float(B)])
    drift = np.array([K == 0])
    # each row deflated before padding (a padded row's cumulative sum is not zero)
    rows = [_cert.deflate(*loop.double(Ks, Bs), drift) for loop in loops]
    n = max(d.shape[1] for d, _ in rows)
    den = np.concatenate([np.pad(d, ((0, 0), (0, n - d.shape[1]))) for d, _ in rows])
    mag = np.concatenate([np.pad(m, ((0, 0), (0, n - m.shape[1]))) for _, m in rows])
    codes = _cert.schur_codes(den, mag)
    for i in np.flatnonzero(codes == _cert.UNDECIDED) if roots else ():
        row, row_mag = _cert.trim(den[i:i + 1], mag[i:i + 1])
        codes[i] = _cert.root_codes(row, row_mag, _cert.companion_roots(row))[0]
        if codes[i] == _cert.UNDECIDED and precise:
            codes[i] = _cert.precise_code(loops[i].builder(K, B, K == 0), budget)
    return codes


def _scene_loop(scene: Scene) -> _Loop:
    _require_sampled(scene)
    return _Loop(scene)


def _grid(scene: Scene, K: Any, B: Any) -> tuple[np.ndarray, np.ndarray, tuple[int, ...]]:
    K = np.asarray(scene.K if K is None else K, dtype=float)
    B = np.asarray(scene.B if B is None else B, dtype=float)
    K, B = np.broadcast_arrays(K, B)
    return K.ravel(), B.ravel(), K.shape


def closed_loop_poles(scene: Scene) -> np.ndarray:
    """Closed-loop poles (in ``z``) of the scene's sampled display, largest modulus first.

    Double-precision eigenvalues where their rounding bound leaves no doubt about the verdict,
    otherwise the roots recomputed in extended precision (decision 0150).

    Parameters
    ----------
    scene : Scene
        Must name the ``sampling`` effect.

    Returns
    -------
    ndarray of complex
        The roots of the loop's characteristic polynomial (without the damper's drift mode
        ``z = 1`` when ``K = 0``, see the module docstring), sorted by decreasing modulus.

    """
    return _scene_poles(scene)[1]


def _scene_poles(scene: Scene) -> tuple[str, np.ndarray, float, float]:
    """The scene's verdict, poles (largest first), ``max |z|`` and ``max |z| - 1``."""
    codes, roots, top, gap = _certified_roots(_scene_loop(scene), np.array([scene.K]),
                                              np.array([scene.B]))
    poles = roots[0]
    poles = poles[np.argsort(-np.abs(poles), kind="stable")]
    return _cert.NAMES[int(codes[0])], poles, float(top[0]), float(gap[0])


def max_pole_modulus(
    scene: Scene,
    stiffness_N_per_m: np.ndarray | float | None = None,
    damping_Ns_per_m: np.ndarray | float | None = None,
) -> np.ndarray | float:
    """Largest closed-loop pole modulus; vectorized over the virtual K and B.

    Parameters
    ----------
    scene : Scene
        The display (device, sampling, delay, filter, other linear stages).
    stiffness_N_per_m, damping_Ns_per_m : array_like, optional
        Virtual stiffness and damping replacing the scene's (broadcast together; default the
        scene's own). A 100 x 100 grid costs one batched eigenvalue call (milliseconds); a
        point whose poles lie too near the unit circle for double precision to tell is
        recomputed in extended precision (decision 0150).

    Returns
    -------
    float or ndarray
        ``max |z_i|`` (rounded to double: :func:`stability_verdict` is the verdict, also where
        ``|z|`` rounds to 1). A float when both are scalars.

    """
    K, B, shape = _grid(scene, stiffness_N_per_m, damping_Ns_per_m)
    _, _, top, _ = _certified_roots(_scene_loop(scene), K, B)
    out = top.reshape(shape)
    return float(out) if out.ndim == 0 else out


def stability_verdict(
    scene: Scene,
    stiffness_N_per_m: np.ndarray | float | None = None,
    damping_Ns_per_m: np.ndarray | float | None = None,
) -> str | np.ndarray:
    """``"stable"``, ``"unstable"`` or ``"undecided"``; vectorized over the virtual K and B.

    Stable: every closed-loop pole is proved inside ``|z| < 1``; unstable: one is proved on or
    outside it; undecided: a pole lies within the rounding bound of the circle even in 768-bit
    arithmetic (a marginal display, e.g. a free mass without damping). The proof is a double
    precision bound where that suffices, extended precision (Smith's theorem) otherwise
    (decision 0150).

    Parameters
    ----------
    scene : Scene
        The display.
    stiffness_N_per_m, damping_Ns_per_m : array_like, optional
        As in :func:`max_pole_modulus`.

    Returns
    -------
    str or ndarray of str

    """
    K, B, shape = _grid(scene, stiffness_N_per_m, damping_Ns_per_m)
    codes, _, _, _ = _certified_roots(_scene_loop(scene), K, B)
    names = np.array([_cert.NAMES[int(c)] for c in codes], dtype=object).reshape(shape)
    return str(names) if names.ndim == 0 else names


def is_stable(
    scene: Scene,
    stiffness_N_per_m: np.ndarray | float | None = None,
    damping_Ns_per_m: np.ndarray | float | None = None,
) -> bool | np.ndarray:
    """Whether the sampled display is proved stable (every closed-loop pole in ``|z| < 1``).

    Parameters
    ----------
    scene : Scene
        The display.
    stiffness_N_per_m, damping_Ns_per_m : array_like, optional
        As in :func:`max_pole_modulus` (vectorized).

    Returns
    -------
    bool or ndarray of bool
        True where :func:`stability_verdict` is ``"stable"``; False where it is unstable or
        undecided (a :class:`~hapfid.exceptions.StabilityWarning` names the undecided).

    """
    verdict = stability_verdict(scene, stiffness_N_per_m, damping_Ns_per_m)
    undecided = np.asarray(verdict == "undecided")
    if undecided.any():
        import warnings

        from ..exceptions import StabilityWarning

        warnings.warn(
            f"{scene.source}: {int(undecided.sum())} stability verdict(s) undecided: a pole lies "
            "on the unit circle within 768-bit rounding (reported as not stable)",
            StabilityWarning, stacklevel=2)
    stable = np.asarray(verdict == "stable")
    return bool(stable) if stable.ndim == 0 else stable


# --- the continuous oracle -----------------------------------------------------------------
@dataclass(frozen=True)
class OracleVerdict:
    """The continuous oracle ``K (T/2 + t_d) < b + B`` with both sides.

    Attributes
    ----------
    lhs_Ns_per_m : float
        ``K tau`` with ``tau = T/2 (if sampled) + t_d``.
    rhs_Ns_per_m : float
        ``b + B``.
    margin_Ns_per_m : float
        ``b + B - K tau`` (the low-frequency effective damping).
    stable : bool
        ``margin > 0``.

    """

    lhs_Ns_per_m: float
    rhs_Ns_per_m: float
    margin_Ns_per_m: float
    stable: bool


def continuous_oracle(scene: Scene) -> OracleVerdict:
    """The continuous model's stability condition ``K (T/2 + t_d) < b + B`` (both sides).

    Parameters
    ----------
    scene : Scene
        The display (sampled or not).

    Returns
    -------
    OracleVerdict

    """
    lhs = scene.K * scene.total_delay_s
    rhs = scene.b + scene.B
    return OracleVerdict(float(lhs), float(rhs), float(rhs - lhs), bool(rhs - lhs > 0))


# --- margins ---------------------------------------------------------------------------------
def _budget() -> _cert.Budget:
    return _cert.Budget(_SEARCH_BUDGET)


def _stable_interval(stable_at: Callable[[np.ndarray], np.ndarray], grid: np.ndarray,
                     anchor: float, toward: str) -> tuple[float, float] | None:
    """The stable interval of a parameter that contains ``anchor`` (edges bisected).

    ``stable_at`` gives verdict codes. If the anchor itself is not proved stable, the nearest
    stable interval in the direction ``toward`` (``"up"`` or ``"down"``) is taken; ``None``
    when there is none on ``grid`` (increasing, positive). An edge at the end of the grid is
    that end. An edge is bisected until the verdict there is undecided (the edge is then known
    as well as the arithmetic allows) or for :data:`_BISECT_STEPS` steps; the value returned is
    proved stable.
    """
    grid = np.unique(np.r_[grid, anchor])
    ok = stable_at(grid) == _cert.STABLE
    i = int(np.searchsorted(grid, anchor))
    step = 1 if toward == "up" else -1
    while 0 <= i < grid.size and not ok[i]:
        i += step
    if not 0 <= i < grid.size:
        return None
    lo = hi = i
    while lo > 0 and ok[lo - 1]:
        lo -= 1
    while hi < grid.size - 1 and ok[hi + 1]:
        hi += 1

    def bisect(good: float, bad: float) -> float:
        for _ in range(_BISECT_STEPS):
            mid = math.sqrt(good * bad)
            if mid in (good, bad):
                break
            code = stable_at(np.array([mid]))[0]
            if code == _cert.UNDECIDED:
                break
            good, bad = (mid, bad) if code == _cert.STABLE else (good, mid)
        return float(good)

    low = float(grid[0]) if lo == 0 else bisect(grid[lo], grid[lo - 1])
    high = float(grid[-1]) if hi == grid.size - 1 else bisect(grid[hi], grid[hi + 1])
    return low, high


def _delay_value(k: int, T: float) -> float:
    """``k T`` to 15 significant digits (18 x 0.5 ms is 0.009 s, not 0.009000000000000001)."""
    return float(f"{k * T:.15g}")


@dataclass(frozen=True)
class DelaySearch:
    """What :func:`largest_delay_s` found: the samples and why the search stopped.

    Attributes
    ----------
    samples : int or None
        The largest ``k`` such that every delay of ``0..k`` samples is proved stable; None
        when even no delay is not.
    seconds : float or None
        ``k T`` rounded to 15 significant digits.
    stopped : str
        ``"edge"`` (``k + 1`` samples is proved unstable), ``"capped"`` (stable up to the
        longest delay searched: a lower bound) or ``"undecided"`` (the verdict at ``k + 1``
        could not be decided within the search's extended-precision budget: a lower bound).

    """

    samples: int | None
    seconds: float | None
    stopped: str


def delay_search(scene: Scene, max_samples: int | None = None) -> DelaySearch:
    """:func:`largest_delay_s` with the samples and the reason the search stopped.

    Parameters
    ----------
    scene : Scene
        The display.
    max_samples : int, optional
        As in :func:`largest_delay_s`.

    Returns
    -------
    DelaySearch

    """
    _require_sampled(scene)
    T = scene.sample_period_s
    if max_samples is None:
        max_samples = _default_max_samples(scene)
    budget = _budget()
    loops: dict[int, _Loop] = {}

    def double(ks: list[int], roots: bool = True) -> np.ndarray:
        """Double-precision verdicts (with their bounds; UNDECIDED where unsure)."""
        return _stable_batch([loops.setdefault(k, _Loop(scene, delay_samples=k)) for k in ks],
                             scene.K, scene.B, None, precise=False, roots=roots)

    def proved(k: int, code: int) -> int:
        if code != _cert.UNDECIDED:
            return code
        return _cert.precise_code(loops[k].builder(scene.K, scene.B, scene.K == 0), budget)

    def bracket(k: int) -> bool:  # the step-down alone: stable with its margin, or not
        return bool(double([k], roots=False)[0] == _cert.STABLE)

    first = proved(0, double([0])[0])
    if first != _cert.STABLE:
        return DelaySearch(None, None, "edge" if first == _cert.UNSTABLE else "undecided")
    # Bracket the edge with the double verdicts (doubling, then bisection; an undecided one
    # counts as not stable), then prove the run from zero delay: every k up to the bracket
    # at once in double, the undecided ones in extended precision in increasing k, and on
    # upward one k at a time while they prove stable (the verdict is the stable run from
    # zero delay, not a bracketing guess; extended precision is spent from the small k up).
    good, bad = 0, 1
    while bad <= max_samples and bracket(bad):
        good, bad = bad, 2 * bad
    bad = min(bad, max_samples + 1)
    while bad - good > 1:
        mid = (good + bad) // 2
        good, bad = (mid, bad) if bracket(mid) else (good, mid)
    codes = double(list(range(good + 1)))
    run, code = -1, _cert.STABLE
    for k in range(good + 1):
        code = proved(k, codes[k])
        if code != _cert.STABLE:
            break
        run = k
    if code == _cert.STABLE:
        while run < max_samples:
            code = proved(run + 1, double([run + 1])[0])
            if code != _cert.STABLE:
                break
            run += 1
    good = run
    stopped = ("capped" if code == _cert.STABLE
               else "undecided" if code == _cert.UNDECIDED else "edge")
    return DelaySearch(good, _delay_value(good, T), stopped)


def largest_delay_s(
    scene: Scene,
    max_samples: int | None = None,
    stiffness_N_per_m: np.ndarray | float | None = None,
    damping_Ns_per_m: np.ndarray | float | None = None,
) -> float | None | np.ndarray:
    """Largest external delay (a whole number of samples) that keeps the display stable.

    Parameters
    ----------
    scene : Scene
        The display; its own delay is replaced by ``k T``, ``k = 0, 1, ...``.
    max_samples : int, optional
        Largest ``k`` examined (default: four times the oracle's bound -- for a damper its
        time constant ``m / B`` -- at least 50 and at most 512); a display stable up to it
        reports it (:class:`StabilityReport` flags that as ``largest_delay_capped``). The
        edge is found by doubling and bisection, then every ``k`` below it is checked.
        Verdicts that need extended precision share a budget (decision 0151), so a tiny
        sample period cannot make the search run for minutes; :func:`delay_search` says
        whether the search ended at an unstable delay, at its cap or at an undecided verdict.
    stiffness_N_per_m, damping_Ns_per_m : array_like, optional
        Virtual K and B replacing the scene's, broadcast together (a grid for an atlas): the
        result is then an array, found by batched doubling and bisection on ``k`` per grid
        point (which assumes the stable delays run from 0 to the edge, as the scalar call
        checks); ``max_samples`` then defaults to four times the largest oracle bound, at
        most 200 samples (a point stable up to the cap reports the cap).

    Returns
    -------
    float, None or ndarray
        ``k T`` (to 15 significant digits) of the largest ``k`` such that every delay of
        ``0..k`` samples is proved stable (the stable run from zero delay); ``None`` when
        even no delay is (NaN in the array form).

    """
    _require_sampled(scene)
    if stiffness_N_per_m is not None or damping_Ns_per_m is not None:
        return _largest_delay_grid(scene, max_samples, stiffness_N_per_m, damping_Ns_per_m)
    return delay_search(scene, max_samples).seconds


def _default_max_samples(scene: Scene) -> int:
    """Four times the oracle's delay bound (for a damper: its time constant m / B), >= 50.

    At most :data:`_MAX_DELAY_SAMPLES` (a display stable that far is reported capped).
    """
    T = scene.sample_period_s
    if scene.K > 0:
        bound = (scene.b + scene.B) / scene.K - T / 2
    else:
        bound = scene.m / scene.B if scene.B > 0 else 0.0
    return min(_MAX_DELAY_SAMPLES, max(50, int(min(4 * bound / T, 1e9)) + 2))


def _largest_delay_grid(scene: Scene, max_samples: int | None, K: Any, B: Any) -> np.ndarray:
    T = scene.sample_period_s
    flatK, flatB, shape = _grid(scene, K, B)
    if max_samples is None:
        positive = flatK[flatK > 0]
        bound = float(np.max((scene.b + flatB[flatK > 0]) / positive)) if positive.size else 0.0
        max_samples = min(_GRID_MAX_SAMPLES, max(50, int(min(4 * bound / T, 1e9)) + 2))
    loops: dict[int, _Loop] = {}
    budget = _budget()

    def stable(idx: np.ndarray, ks: np.ndarray) -> np.ndarray:
        out = np.zeros(idx.size, dtype=bool)
        for k in np.unique(ks):
            sel = ks == k
            loop = loops.setdefault(int(k), _Loop(scene, delay_samples=int(k)))
            cells = idx[sel]
            den, mag = loop.double(flatK[cells], flatB[cells])
            den, mag = _cert.deflate(den, mag, flatK[cells] == 0)
            codes = _cert.schur_codes(den, mag)
            for j in np.flatnonzero(codes == _cert.UNDECIDED):
                row, row_mag = _cert.trim(den[j:j + 1], mag[j:j + 1])
                codes[j] = _cert.root_codes(row, row_mag, _cert.companion_roots(row))[0]
                if codes[j] != _cert.UNDECIDED:
                    continue
                c = cells[j]
                codes[j] = _cert.precise_code(
                    loop.builder(flatK[c], flatB[c], flatK[c] == 0), budget)
            out[sel] = codes == _cert.STABLE
        return out

    everything = np.arange(flatK.size)
    ok0 = stable(everything, np.zeros(flatK.size, dtype=int))
    good = np.where(ok0, 0, -1)
    bad = np.full(flatK.size, max_samples + 1)
    # doubling (small margins stay cheap: low-degree polynomials), then bisection
    probe = np.ones(flatK.size, dtype=int)
    doubling = ok0.copy()
    while doubling.any():
        idx = np.flatnonzero(doubling)
        ks = np.minimum(probe[idx], max_samples)
        ok = stable(idx, ks)
        good[idx[ok]] = ks[ok]
        bad[idx[~ok]] = ks[~ok]
        probe[idx] *= 2
        doubling[idx[~ok | (ks >= max_samples)]] = False
    active = ok0 & (bad - good > 1)
    while active.any():
        idx = np.flatnonzero(active)
        mid = (good[idx] + bad[idx]) // 2
        ok = stable(idx, mid)
        good[idx[ok]] = mid[ok]
        bad[idx[~ok]] = mid[~ok]
        active = ok0 & (bad - good > 1)
    values = np.array([_delay_value(int(g), T) if g >= 0 else np.nan for g in good])
    return values.reshape(shape)


def longest_sample_period_s(scene: Scene, factor: float = _PERIOD_FACTOR) -> float | None:
    """Longest sample period that keeps the display stable, the delay held in samples.

    Parameters
    ----------
    scene : Scene
        The display; its delay is held as a whole number of samples while ``T`` varies (the
        filter's cut-off in rad/s and the device stay as they are).
    factor : float
        Periods from ``T / factor`` to ``T * factor`` are searched.

    Returns
    -------
    float or None
        The upper edge (s) of the stable interval of ``T`` containing the scene's ``T`` (or the
        nearest stable one below it), proved stable, bisected 40 times or until the next
        period tried is undecided; ``None`` if none is found down to ``T / factor``.

    """
    _require_sampled(scene)
    T = scene.sample_period_s
    grid = np.geomspace(T / factor, T * factor, 121)
    budget = _budget()

    def stable_at(periods: np.ndarray) -> np.ndarray:
        loops = [_Loop(scene, sample_period_s=float(t)) for t in periods]
        return _stable_batch(loops, scene.K, scene.B, budget)

    interval = _stable_interval(stable_at, grid, T, "down")
    return None if interval is None else interval[1]


def lowest_cutoff_rad_s(scene: Scene, factor: float = 1e4) -> float | None:
    """Lowest velocity-filter cut-off that keeps the display stable.

    Parameters
    ----------
    scene : Scene
        The display; a scene without a filter is searched from the Nyquist frequency down.
    factor : float
        Cut-offs from ``w / factor`` to the largest of ``w`` and ``10 pi / T`` are searched.

    Returns
    -------
    float or None
        The lower edge (rad/s) of the stable interval of cut-offs containing the scene's own
        (or, if the scene is unstable, the nearest stable one above it); ``0.0`` ("any") when
        the display is stable at every cut-off searched -- always so for a stable display
        without a virtual damper (``B = 0``: the filter acts on nothing); ``None`` when no
        cut-off in the range is stable -- always so for an unstable display with ``B = 0``.

    """
    _require_sampled(scene)
    T = scene.sample_period_s
    w = scene.cutoff_rad_s if math.isfinite(scene.cutoff_rad_s) else math.pi / T
    top = max(w, 10 * math.pi / T)
    grid = np.geomspace(w / factor, top, 161)
    budget = _budget()

    def stable_at(cutoffs: np.ndarray) -> np.ndarray:
        loops = [_Loop(scene, cutoff_rad_s=float(c)) for c in cutoffs]
        return _stable_batch(loops, scene.K, scene.B, budget)

    if scene.B == 0:
        return 0.0 if stable_at(np.array([w]))[0] == _cert.STABLE else None
    interval = _stable_interval(stable_at, grid, w, "up")
    if interval is None:
        return None
    return 0.0 if interval[0] <= grid[0] else interval[0]


# --- the report --------------------------------------------------------------------------------
@dataclass(frozen=True, repr=False)
class StabilityReport:
    """Everything ``hapfid margin`` says about a display.

    Attributes
    ----------
    scene : str
        Scene name.
    stable : bool
        The display is proved stable (the sampled loop's verdict; the continuous oracle's for
        an unsampled scene).
    basis : str
        ``"exact sampled-data loop"`` or ``"continuous oracle (scene not sampled)"``.
    max_pole_modulus : float
        Largest closed-loop pole modulus (NaN for an unsampled scene).
    poles : list of complex
        The closed-loop poles, largest first.
    oracle : OracleVerdict
        The continuous oracle with both sides.
    colgate : dict
        Colgate's passivity condition ``b > K T/2 + |B|`` with both sides
        (:func:`hapfid.theory.passivity.colgate_condition`).
    energy_bands_rad_s : list of (float, float)
        Frequency bands where ``Re Z < 0`` (the display generates energy): of the hybrid
        model (a continuous hand force) up to Nyquist for a sampled scene, of the continuous
        model over the band otherwise.
    largest_delay_s, longest_sample_period_s, lowest_cutoff_rad_s : float or None
        The margins (see the functions of the same names).
    warnings : list of str
        Plain-language warnings (instability, disagreement with the oracle, activity).
    B_is_zero : bool
        The scene has no virtual damping (the cut-off then changes nothing).
    largest_delay_capped : bool
        The display is stable up to the longest delay searched (``largest_delay_s`` is then
        a lower bound).
    verdict : str
        ``"stable"``, ``"unstable"`` or ``"undecided"`` (:func:`stability_verdict`; an
        unsampled scene's is the oracle's).
    max_pole_modulus_minus_one : float
        ``max |z| - 1`` computed without cancellation (``-5.5e-09`` where ``|z|`` rounds to
        0.9999999945; NaN for an unsampled scene).
    largest_delay_samples : int or None
        ``largest_delay_s`` in whole samples.
    largest_delay_stopped : str
        Why the delay search stopped (:class:`DelaySearch`): ``"edge"``, ``"capped"``,
        ``"undecided"``, or ``""`` when not searched.
    longest_sample_period_capped : bool
        The display is stable up to the longest period searched (``1000 T``: a lower bound).

    """

    scene: str
    stable: bool
    basis: str
    max_pole_modulus: float
    poles: list[complex]
    oracle: OracleVerdict
    colgate: dict[str, Any]
    energy_bands_rad_s: list[tuple[float, float]]
    largest_delay_s: float | None
    longest_sample_period_s: float | None
    lowest_cutoff_rad_s: float | None
    warnings: list[str] = field(default_factory=list)
    B_is_zero: bool = False
    largest_delay_capped: bool = False
    verdict: str = ""
    max_pole_modulus_minus_one: float = float("nan")
    largest_delay_samples: int | None = None
    largest_delay_stopped: str = ""
    longest_sample_period_capped: bool = False

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready mapping (complex poles as ``[re, im]``)."""
        return {
            "scene": self.scene,
            "stable": self.stable,
            "verdict": self.verdict,
            "basis": self.basis,
            "max_pole_modulus": self.max_pole_modulus,
            "max_pole_modulus_minus_one": self.max_pole_modulus_minus_one,
            "poles": [[float(p.real), float(p.imag)] for p in self.poles],
            "oracle": {
                "condition": "K (T/2 + t_d) < b + B",
                "K_tau_Ns_per_m": self.oracle.lhs_Ns_per_m,
                "b_plus_B_Ns_per_m": self.oracle.rhs_Ns_per_m,
                "margin_Ns_per_m": self.oracle.margin_Ns_per_m,
                "stable": self.oracle.stable,
            },
            "passivity": {
                "colgate": self.colgate,
                "energy_generating_bands_rad_s": [list(b) for b in self.energy_bands_rad_s],
                "passive_on_grid": not self.energy_bands_rad_s,
            },
            "largest_delay_s": self.largest_delay_s,
            "largest_delay_samples": self.largest_delay_samples,
            "largest_delay_capped": self.largest_delay_capped,
            "largest_delay_stopped": self.largest_delay_stopped,
            "longest_sample_period_s": self.longest_sample_period_s,
            "longest_sample_period_capped": self.longest_sample_period_capped,
            "lowest_cutoff_rad_s": self.lowest_cutoff_rad_s,
            "lowest_cutoff_hz": (None if self.lowest_cutoff_rad_s is None
                                 else self.lowest_cutoff_rad_s / (2 * math.pi)),
            "warnings": list(self.warnings),
        }

    def format(self) -> str:
        """Human-readable summary (what ``hapfid margin`` prints)."""
        o = self.oracle
        c = self.colgate
        lines = [f"scene {self.scene}: {self._verdict_word()} ({self.basis})"]
        if math.isfinite(self.max_pole_modulus):
            lines.append(f"  largest closed-loop pole |z| = {self.max_pole_modulus:.6f} "
                         f"(|z| - 1 = {self.max_pole_modulus_minus_one:+.4g}; stable iff < 1)")
        lines += [
            f"  continuous oracle K (T/2 + t_d) < b + B: {o.lhs_Ns_per_m:.4g} "
            f"{'<' if o.stable else '>='} {o.rhs_Ns_per_m:.4g} N s/m (margin "
            f"{o.margin_Ns_per_m:+.4g} N s/m): {'stable' if o.stable else 'unstable'}",
            f"  Colgate passivity b > K T/2 + |B|: {c['b_Ns_per_m']:.4g} "
            f"{'>' if c['passive'] else '<='} {c['rhs_Ns_per_m']:.4g} N s/m: "
            f"{'passive' if c['passive'] else 'not guaranteed passive'} (ignores delay and "
            "filter)",
        ]
        if self.energy_bands_rad_s:
            bands = ", ".join(f"{a:.4g}-{b:.4g}" for a, b in self.energy_bands_rad_s)
            lines.append(f"  energy-generating bands (Re Z < 0): {bands} rad/s")
        else:
            top = "Nyquist" if math.isfinite(self.max_pole_modulus) else "the band's top"
            lines.append(f"  Re Z >= 0 on the whole grid up to {top} (no energy-generating band)")

        def show(value: float | None, unit: str, scale: float = 1.0) -> str:
            return "none (unstable even at zero)" if value is None else \
                f"{value * scale:.4g} {unit}"

        if self.lowest_cutoff_rad_s is None:
            cutoff = "none (no cut-off makes it stable" + (
                ": B = 0, the filter acts on no virtual damper)" if self.B_is_zero else ")")
        elif self.lowest_cutoff_rad_s == 0.0:
            cutoff = "any (stable at every cut-off searched)"
        else:
            cutoff = (f"{self.lowest_cutoff_rad_s:.4g} rad/s "
                      f"({self.lowest_cutoff_rad_s / (2 * math.pi):.4g} Hz)")
        if not math.isfinite(self.max_pole_modulus):  # not sampled: no exact loop to search
            lines.append("  margins: not searched (the scene is not sampled; add 'sampling: {}')")
            lines += [f"  WARNING: {w}" for w in self.warnings]
            return "\n".join(lines)
        delay = show(self.largest_delay_s, "ms", 1e3)
        if self.largest_delay_samples is not None:
            delay += f" ({self.largest_delay_samples} samples)"
        if self.largest_delay_capped:
            delay = f">= {delay} (stable up to the longest delay searched)"
        elif self.largest_delay_stopped == "undecided":
            delay = (f">= {delay} (one sample more is undecided within the search's "
                     "extended-precision budget)")
        period = show(self.longest_sample_period_s, "ms", 1e3)
        if self.longest_sample_period_capped:
            period = f">= {period} (stable up to the longest period searched)"
        lines += [
            f"  largest stable delay: {delay}",
            f"  longest stable sample period (delay held in samples): {period}",
            f"  lowest stable velocity-filter cut-off: {cutoff}",
        ]
        lines += [f"  WARNING: {w}" for w in self.warnings]
        return "\n".join(lines)

    # --- tables and notebooks -------------------------------------------------------------
    #: Unit of each column of :meth:`to_frame` (``""``: dimensionless; None: text, flags).
    FRAME_UNITS: ClassVar[dict[str, str | None]] = {
        "scene": None, "stable": None, "verdict": None, "basis": None,
        "max_pole_modulus": "", "max_pole_modulus_minus_one": "", "n_poles": "",
        "largest_delay_s": "s", "largest_delay_samples": "", "largest_delay_capped": None,
        "longest_sample_period_s": "s", "lowest_cutoff_rad_s": "rad/s",
        "lowest_cutoff_hz": "Hz", "oracle_K_tau_Ns_per_m": "N s/m",
        "oracle_b_plus_B_Ns_per_m": "N s/m", "oracle_margin_Ns_per_m": "N s/m",
        "oracle_stable": None, "colgate_passive": None, "n_energy_bands": "",
        "warnings": None, "report_json": None,
    }

    def to_frame(self) -> Any:
        """The report as a one-row table; ``pd.concat`` of several compares displays.

        Returns
        -------
        pandas.DataFrame
            The verdict, the largest pole modulus, the margins (NaN where there is none), the
            oracle's sides, Colgate's verdict, the number of energy-generating bands and the
            warnings (joined by ``" | "``); units in the names and in
            ``frame.attrs["units"]``. ``report_json`` holds the whole report (poles and
            bands included): :meth:`from_frame` gives the reports back exactly.

        """
        import json

        from .._frames import frame, jsonable

        def number(value: float | None) -> float:
            return float("nan") if value is None else float(value)

        record = {**self.to_dict(), "B_is_zero": self.B_is_zero}
        row = {
            "scene": [self.scene], "stable": [self.stable], "verdict": [self.verdict],
            "basis": [self.basis], "max_pole_modulus": [self.max_pole_modulus],
            "max_pole_modulus_minus_one": [self.max_pole_modulus_minus_one],
            "n_poles": [len(self.poles)],
            "largest_delay_s": [number(self.largest_delay_s)],
            "largest_delay_samples": [number(self.largest_delay_samples)],
            "largest_delay_capped": [self.largest_delay_capped],
            "longest_sample_period_s": [number(self.longest_sample_period_s)],
            "lowest_cutoff_rad_s": [number(self.lowest_cutoff_rad_s)],
            "lowest_cutoff_hz": [number(record["lowest_cutoff_hz"])],
            "oracle_K_tau_Ns_per_m": [self.oracle.lhs_Ns_per_m],
            "oracle_b_plus_B_Ns_per_m": [self.oracle.rhs_Ns_per_m],
            "oracle_margin_Ns_per_m": [self.oracle.margin_Ns_per_m],
            "oracle_stable": [self.oracle.stable],
            "colgate_passive": [bool(self.colgate.get("passive", False))],
            "n_energy_bands": [len(self.energy_bands_rad_s)],
            "warnings": [" | ".join(self.warnings)],
            "report_json": [json.dumps(jsonable(record))],
        }
        return frame(row, self.FRAME_UNITS)

    @classmethod
    def from_frame(cls, frame: Any) -> list[StabilityReport]:
        """The reports of a :meth:`to_frame` table (one per row), from ``report_json``.

        Parameters
        ----------
        frame : pandas.DataFrame
            Rows written by :meth:`to_frame`.

        Returns
        -------
        list of StabilityReport

        """
        import json

        out = []
        for text in frame["report_json"]:
            d = json.loads(text)
            o = d["oracle"]
            out.append(cls(
                scene=d["scene"], stable=d["stable"], basis=d["basis"],
                max_pole_modulus=float(d["max_pole_modulus"]),
                poles=[complex(re, im) for re, im in d["poles"]],
                oracle=OracleVerdict(float(o["K_tau_Ns_per_m"]), float(o["b_plus_B_Ns_per_m"]),
                                     float(o["margin_Ns_per_m"]), bool(o["stable"])),
                colgate=dict(d["passivity"]["colgate"]),
                energy_bands_rad_s=[tuple(b) for b in
                                    d["passivity"]["energy_generating_bands_rad_s"]],
                largest_delay_s=d["largest_delay_s"],
                longest_sample_period_s=d["longest_sample_period_s"],
                lowest_cutoff_rad_s=d["lowest_cutoff_rad_s"],
                warnings=list(d["warnings"]), B_is_zero=bool(d["B_is_zero"]),
                largest_delay_capped=bool(d["largest_delay_capped"]),
                verdict=d["verdict"],
                max_pole_modulus_minus_one=float(d["max_pole_modulus_minus_one"]),
                largest_delay_samples=d["largest_delay_samples"],
                largest_delay_stopped=d["largest_delay_stopped"],
                longest_sample_period_capped=bool(d["longest_sample_period_capped"]),
            ))
        return out

    def _verdict_word(self) -> str:
        word = self.verdict or ("stable" if self.stable else "unstable")
        return word.upper()

    def _summary(self) -> list[tuple[str, str]]:
        from .._frames import quantity

        def ms(value: float | None) -> str:
            return "none" if value is None else quantity(value * 1e3, "ms")

        rows = [("verdict", f"{self._verdict_word()} ({self.basis})")]
        if math.isfinite(self.max_pole_modulus):
            rows.append(("largest pole |z|", quantity(self.max_pole_modulus, "", 6)))
            cutoff = self.lowest_cutoff_rad_s
            rows.append(("margins", f"delay {ms(self.largest_delay_s)}"
                         f"{' (capped)' if self.largest_delay_capped else ''}, sample period "
                         f"{ms(self.longest_sample_period_s)}, cut-off "
                         f"{'none' if cutoff is None else quantity(cutoff, 'rad/s')}"))
        rows.append(("oracle K (T/2 + t_d) < b + B",
                     f"margin {quantity(self.oracle.margin_Ns_per_m, 'N s/m')}"))
        rows.append(("energy-generating bands", str(len(self.energy_bands_rad_s))))
        return rows

    def __repr__(self) -> str:
        inner = "; ".join(f"{k} {v}" for k, v in self._summary())
        return f"StabilityReport({self.scene!r}; {inner})"

    def _repr_html_(self) -> str:
        from .._frames import summary_html

        rows = self._summary() + [("warning", w) for w in self.warnings]
        return summary_html(f"StabilityReport {self.scene}", rows)


def stability_report(scene: Scene, *, margins: bool = True, n_points: int = 2000
                     ) -> StabilityReport:
    """Stability, passivity and margins of a display (what ``hapfid margin`` reports).

    Parameters
    ----------
    scene : Scene
        The display.
    margins : bool
        Also search the largest delay, longest sample period and lowest cut-off.
    n_points : int
        Points of the grid (from the band's lower end to Nyquist) on which ``Re Z < 0`` is
        searched.

    Returns
    -------
    StabilityReport

    """
    from .impedance import closed_loop_impedance
    from .passivity import colgate_condition, energy_generating_bands

    oracle = continuous_oracle(scene)
    sampled = scene.has(Sampling.name)
    notes: list[str] = []
    if sampled:
        verdict, poles, rho, gap = _scene_poles(scene)
        stable, basis = verdict == "stable", "exact sampled-data loop"
        top = math.pi / scene.sample_period_s
        model = "hybrid"
    else:
        poles, rho, gap = np.zeros(0, dtype=complex), float("nan"), float("nan")
        stable, basis = oracle.stable, "continuous oracle (scene not sampled)"
        verdict = "stable" if stable else "unstable"
        top = scene.band["omega_max_rad_s"]
        model = "continuous"
    low = min(scene.band["omega_min_rad_s"], top / 10)
    grid = np.geomspace(low, top, n_points)
    if sampled:
        grid = grid[grid < top * (1 - 1e-9)]
    Z = closed_loop_impedance(scene, grid, model)
    bands = energy_generating_bands(Z, grid)
    colgate = colgate_condition(scene)
    if verdict == "undecided":
        notes.append(
            f"{scene.name}: the verdict is UNDECIDED: the largest closed-loop pole lies on the "
            f"unit circle within 768-bit rounding (|z| - 1 = {gap:+.3g}): the display is "
            "marginal, neither proved stable nor proved unstable"
        )
    elif not stable:
        notes.append(
            f"{scene.name} is UNSTABLE ({basis}"
            + (f": a closed-loop pole at |z| = {rho:.4f} >= 1" if sampled else "")
            + "): a capture of it diverges"
        )
    if sampled and verdict != "undecided" and stable != oracle.stable:
        notes.append(
            f"the continuous oracle says {'stable' if oracle.stable else 'unstable'} but the "
            f"exact sampled loop is {'stable' if stable else 'unstable'}: trust the exact verdict"
        )
    if bands:
        notes.append(
            f"Re Z < 0 on {len(bands)} band(s): the display generates energy there and is not "
            "passive (coupled to a passive hand it may still go unstable)"
        )
    delay = delay_search(scene) if margins and sampled else None
    period = longest_sample_period_s(scene) if margins and sampled else None
    report = StabilityReport(
        scene=scene.name, stable=bool(stable), basis=basis, max_pole_modulus=rho,
        poles=[complex(p) for p in poles], oracle=oracle, colgate=colgate,
        energy_bands_rad_s=bands,
        largest_delay_s=None if delay is None else delay.seconds,
        largest_delay_capped=delay is not None and delay.stopped == "capped",
        longest_sample_period_s=period,
        longest_sample_period_capped=period is not None
        and period >= _PERIOD_FACTOR * scene.sample_period_s * (1 - 1e-12),
        lowest_cutoff_rad_s=lowest_cutoff_rad_s(scene) if margins and sampled else None,
        warnings=notes,
        B_is_zero=scene.B == 0,
        verdict=verdict,
        max_pole_modulus_minus_one=gap,
        largest_delay_samples=None if delay is None else delay.samples,
        largest_delay_stopped="" if delay is None else delay.stopped,
    )
    return report
