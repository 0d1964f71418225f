"""Bode and effective-impedance panels: the layout every impedance figure shares.

Left column: |Z| and the phase of Z (unwrapped, or wrapped when a curve turns through many
cycles), then the higher-order effective impedances (EIF, EJF) where they apply. Right column:
effective stiffness, damping and mass. ES and EM are drawn only where the phase makes them
apply -- a gap, never a zero line (decision 0075); ED is drawn at every frequency (ED = Re Z),
so that the energy-generating regions where it is negative are visible, and they are named on
the panel; its axis keeps the curves' bulk when a pole sends one of them off scale, and marks
the spikes. Labels, numbers and legend placement come from :mod:`hapfid.plots.labels`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import matplotlib.pyplot as plt
import numpy as np

from ..theory.effective import EffectiveImpedances
from . import labels
from .style import apply_style

__all__ = ["SPIKE_SPANS", "Curve", "Mark", "bode_effective_figure"]


@dataclass(frozen=True)
class Curve:
    """One impedance drawn on every panel.

    Attributes
    ----------
    label : str
        Legend label.
    Z : ndarray of complex
        The impedance at the figure's frequencies.
    effective : EffectiveImpedances
        Its effective impedances at the same frequencies.
    linestyle : str
        Matplotlib line style.
    color : str or None
        Matplotlib colour; None takes the next of the shared cycle.
    band : tuple of ndarray, optional
        ``(lower, upper)`` confidence band of ``Z`` (estimates), drawn shaded.

    """

    label: str
    Z: np.ndarray
    effective: EffectiveImpedances
    linestyle: str = "-"
    color: str | None = None
    band: tuple[np.ndarray, np.ndarray] | None = None  # (lower, upper) |Z| error band


@dataclass(frozen=True)
class Mark:
    """A frequency marked on every panel (bandwidths, cut-offs, Nyquist).

    Attributes
    ----------
    omega_rad_s : float
        The marked frequency in rad/s.
    label : str
        Its legend label.
    color : str or None
        Matplotlib colour; None for the default.
    kind : str
        What it marks (a key of :data:`hapfid.plots.theory.MARKS`, e.g. ``"nyquist"``).

    """

    omega_rad_s: float
    label: str
    color: str | None = None
    kind: str = ""


_PANELS = (("mag", 0, 0), ("phase", 1, 0), ("high", 2, 0), ("ES", 0, 1), ("ED", 1, 1), ("EM", 2, 1))


#: ED values this many robust spans beyond the bulk of the curves are drawn off scale.
SPIKE_SPANS = 5.0


def bode_effective_figure(
    curves: Sequence[Curve], marks: Sequence[Mark] = (), title: str = "", *,
    phase: str = "auto", ed_scale: str = "auto",
) -> plt.Figure:
    """Draw Bode magnitude, phase and the effective impedances of ``curves``.

    Presentation follows :mod:`hapfid.plots.labels` (decision 0075): ES, EM, EIF and EJF are
    drawn only where the phase makes them apply (a gap, never a zero line; a panel where no
    curve applies says so); ED = Re Z is drawn at every frequency and where it is negative
    (the display generates energy) the figure says from which frequency; each curve keeps
    its own line style on every panel (EIF and EJF are told apart by markers, with a key);
    marked frequencies are labelled above the top panels, never over the curves.

    Parameters
    ----------
    curves : sequence of Curve
        Impedances on one frequency grid each (their ``effective.omega``).
    marks : sequence of Mark
        Frequencies marked with a dashed vertical line on every panel.
    title : str
        Figure title.
    phase : {"auto", "unwrapped", "wrapped"}
        Phase of Z as unwrapped or wrapped to (-180, 180] deg; ``"auto"`` wraps when a
        curve's unwrapped phase spans more than 360 deg (a sampled model above Nyquist
        turns through many cycles, which would flatten every other curve).
    ed_scale : {"auto", "full"}
        ``"auto"``: when a curve's ED has spikes (a pole) more than :data:`SPIKE_SPANS`
        times the curves' 2-98 % span beyond it, the ED axis keeps the bulk's scale and the
        off-scale excursions are marked at the axis edge (triangles) with their extreme
        noted; ``"full"``: the axis spans every value.

    Returns
    -------
    matplotlib.figure.Figure

    """
    apply_style()
    fig, axes = plt.subplots(3, 2, figsize=(7.2, 6.6), sharex=True, layout="constrained")
    ax = {name: axes[r, c] for name, r, c in _PANELS}
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    drawn_high: set[str] = set()
    drawn = {"ES": False, "EM": False}
    negative_ed: list[str] = []
    for i, curve in enumerate(curves):
        color = curve.color or colors[i % len(colors)]
        eff, w = curve.effective, curve.effective.omega
        style = {"color": color, "linestyle": curve.linestyle}
        ax["mag"].loglog(w, np.abs(curve.Z), label=labels.symbols(curve.label), **style)
        if curve.band is not None:
            ax["mag"].fill_between(w, *curve.band, color=color, alpha=0.2, linewidth=0)
        ax["phase"].semilogx(w, _phase_to_draw(curves, eff.phase_deg, phase), **style)
        for name in ("ES", "EM"):
            values = labels.applicable(eff, name)
            if np.any(np.isfinite(values)):
                drawn[name] = True
                ax[name].semilogx(w, values, **style)
        ax["ED"].semilogx(w, eff.ED, **style)
        runs = [r for r in labels.sign_runs(w, np.where(np.isfinite(curve.Z), eff.ED, np.nan))
                if np.log10(r[1] / r[0]) >= _MIN_RUN_DECADES]  # not an estimate's noise
        if runs and len(w):
            where = (labels.describe_runs(runs, (w[0], w[-1])) if len(runs) == 1 else
                     f"in {len(runs)} intervals from "
                     f"{labels.format_quantity(runs[0][0], 'rad/s')} on")
            negative_ed.append(f"{labels.symbols(curve.label)} {where}")
        for name in _HIGH_ORDER:
            values = labels.applicable(eff, name)
            if np.any(np.isfinite(values)):
                drawn_high.add(name)
                ax["high"].semilogx(w, values, marker=_HIGH_ORDER[name], markevery=_every(w),
                                    markersize=3, **style)
    _draw_marks(axes, marks)
    if ed_scale == "auto":
        _limit_spikes(ax["ED"], curves, colors, "N s/m")
    elif ed_scale != "full":
        raise ValueError(f"ed_scale must be 'auto' or 'full', got {ed_scale!r}")
    if _wraps(curves, phase):
        ax["phase"].set_ylim(-190.0, 190.0)
        ax["phase"].text(0.01, 0.02, "phase wrapped to (−180°, 180°]", fontsize="x-small",
                         color="0.3", transform=ax["phase"].transAxes)
    ax["mag"].set_ylabel(labels.axis_label("mag"))
    ax["phase"].set_ylabel(labels.axis_label("phase"))
    ax["phase"].yaxis.set_major_locator(_PHASE_TICKS())
    ax["high"].set_ylabel(f"{labels.axis_label('EIF')}, {labels.axis_label('EJF')}")
    for name in ("ES", "ED", "EM"):
        ax[name].set_ylabel(labels.axis_label(name))
    ax["ED"].axhline(0.0, color="0.4", linewidth=0.6)
    for a in axes[-1]:
        a.set_xlabel(labels.axis_label("omega"))
    for name, where in (("ES", "[−180°, 0°]"), ("EM", "[0°, 180°]")):
        if not drawn[name]:
            _empty_note(ax[name], f"{name} does not apply in this band:\n"
                                  f"the phase of Z is never in {where}")
    if drawn_high:
        keys = [plt.Line2D([], [], color="0.3", marker=_HIGH_ORDER[n], markersize=3,
                           linestyle="-", label=n) for n in _HIGH_ORDER if n in drawn_high]
        labels.place_legend(ax["high"], keys, [k.get_label() for k in keys],
                            fontsize="x-small", title="markers", title_fontsize="x-small")
    else:
        _empty_note(ax["high"], "EIF and EJF do not apply in this band:\n"
                                "the phase of Z stays in [−90°, 90°]")
    handles, names = ax["mag"].get_legend_handles_labels()
    width_pt = fig.get_figwidth() * 72.0
    ncol = min(len(curves), 4)
    while ncol > 1 and max(labels.text_width_pt(n, 7) for n in names) * ncol > 0.8 * width_pt:
        ncol -= 1
    footnote = ("Effective impedances are drawn only where the phase of Z makes them apply "
                "(Fig. 2); ED = Re Z at every frequency.")
    if negative_ed:
        footnote += " ED < 0 (the display generates energy): " + "; ".join(negative_ed) + "."
    fig.legend(handles, names, loc="outside lower center", ncol=ncol, frameon=False,
               title=labels.fit_text(footnote, 0.95 * width_pt, 6), title_fontsize=6)
    if title:  # long computed titles wrap to the figure's width instead of running off it
        fig.suptitle(labels.fit_text(labels.symbols(title), 0.95 * width_pt, 8), fontsize=8)
    return fig


#: An ED < 0 stretch narrower than this (decades) is not remarked (an estimate's noise).
_MIN_RUN_DECADES = 0.05

#: Higher-order effective impedances on the third left panel, told apart by marker.
_HIGH_ORDER = {"EIF": "v", "EJF": "^"}


def _PHASE_TICKS() -> plt.MaxNLocator:
    # Degrees in steps of 15, 30, 45 or 90 (never only the two ends of a small span).
    return plt.MaxNLocator(nbins=6, steps=[1.5, 3, 4.5, 9, 10], min_n_ticks=3)


def _every(w: np.ndarray) -> int:
    return max(1, len(w) // 25)


def _empty_note(axis: plt.Axes, text: str) -> None:
    axis.text(0.5, 0.5, text, transform=axis.transAxes, ha="center", va="center",
              color="0.35", fontsize="small", zorder=5,
              bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.9})
    axis.set_yticks([])


def _draw_marks(axes: np.ndarray, marks: Sequence[Mark]) -> None:
    """Dashed lines on every panel; labels above the top panels, never over the curves.

    Each label is centred on its line (kept inside the axes' width) in the lowest row above
    the axes where it overlaps no other label, measured with the font.
    """
    shown = sorted((m for m in marks if np.isfinite(m.omega_rad_s) and m.omega_rad_s > 0),
                   key=lambda m: m.omega_rad_s)
    for mark in shown:
        for a in axes.ravel():
            a.axvline(mark.omega_rad_s, color=mark.color or "0.3", linestyle="--",
                      linewidth=0.7)
    if not shown:
        return
    fig = axes[0, 0].figure
    labels.lay_out(fig)  # the axes' extent, to measure the labels against
    for top in axes[0]:
        box = top.get_window_extent()
        scale = 72.0 / fig.dpi  # display pixels -> points
        lo, hi = (np.log10(v) for v in top.get_xlim())
        rows: list[list[tuple[float, float]]] = []  # occupied [x0, x1] in points, per row
        for mark in shown:
            text = labels.symbols(mark.label)
            width = labels.text_width_pt(text, _MARK_FONT) + 10.0  # with a gap either side
            x = (np.log10(mark.omega_rad_s) - lo) / (hi - lo) * box.width * scale
            right = box.width * scale
            # centred on its line, or flush with the axes' edge it would run past
            x0, ha, at = x - width / 2, "center", x / right
            if x0 + width > right:
                x0, ha, at = right - width, "right", 1.0
            elif x0 < 0:
                x0, ha, at = 0.0, "left", 0.0
            row = next((k for k, taken in enumerate(rows)
                        if all(x0 + width <= a or x0 >= b for a, b in taken)), len(rows))
            if row == len(rows):
                rows.append([])
            rows[row].append((x0, x0 + width))
            top.annotate(text, (at, 1.0), xycoords="axes fraction",
                         xytext=(0, 2 + 8.5 * row), textcoords="offset points", ha=ha,
                         va="bottom", fontsize=_MARK_FONT, color=mark.color or "0.3",
                         annotation_clip=False)


_MARK_FONT = 6.0


def _wraps(curves: Sequence[Curve], phase: str) -> bool:
    if phase not in ("auto", "unwrapped", "wrapped"):
        raise ValueError(f"phase must be 'auto', 'unwrapped' or 'wrapped', got {phase!r}")
    if phase != "auto":
        return phase == "wrapped"
    return any(np.nanmax(c.effective.phase_deg) - np.nanmin(c.effective.phase_deg) > 360.0
               for c in curves if np.any(np.isfinite(c.effective.phase_deg)))


def _phase_to_draw(curves: Sequence[Curve], phase_deg: np.ndarray, phase: str) -> np.ndarray:
    if not _wraps(curves, phase):
        return phase_deg
    wrapped = np.mod(phase_deg + 180.0, 360.0) - 180.0
    jumps = np.flatnonzero(np.abs(np.diff(wrapped)) > 180.0)
    out = wrapped.astype(float).copy()
    out[jumps] = np.nan  # no vertical line across a wrap
    return out


def _limit_spikes(axis: plt.Axes, curves: Sequence[Curve], colors: list, unit: str) -> None:
    """Keep the ED axis at the curves' bulk and mark off-scale spikes at its edge."""
    values = [np.asarray(c.effective.ED, float) for c in curves]
    finite = np.concatenate([v[np.isfinite(v)] for v in values]) if values else np.zeros(0)
    if finite.size < 10:
        return
    lo, hi = np.percentile(finite, [2.0, 98.0])
    span = max(hi - lo, 1e-12 * max(abs(lo), abs(hi), 1.0))
    if finite.min() >= lo - SPIKE_SPANS * span and finite.max() <= hi + SPIKE_SPANS * span:
        return
    bottom, top = lo - 0.3 * span, hi + 0.3 * span
    axis.set_ylim(bottom, top)
    extremes = []
    for i, (curve, v) in enumerate(zip(curves, values, strict=True)):
        w = curve.effective.omega
        color = curve.color or colors[i % len(colors)]
        for edge, off, marker in ((top, v > top, "^"), (bottom, v < bottom, "v")):
            if not np.any(off):
                continue
            runs = np.split(np.flatnonzero(off), np.flatnonzero(np.diff(np.flatnonzero(off)) > 1)
                            + 1)
            peaks = [r[np.argmax(np.abs(v[r]))] for r in runs]
            axis.plot(w[peaks], np.full(len(peaks), edge), linestyle="none", marker=marker,
                      color=color, markersize=4, clip_on=False)
            extremes.append(float(v[peaks][np.argmax(np.abs(v[peaks]))]))
    if extremes:
        worst = max(extremes, key=abs)
        axis.text(0.02, 0.96, f"off scale (triangles): to {labels.format_quantity(worst, unit)}",
                  transform=axis.transAxes, ha="left", va="top", fontsize="x-small",
                  color="0.3")
