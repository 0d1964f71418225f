"""The one place that decides how figures and tables *present* numbers (decision 0075).

Every figure (``hapfid.plots`` and ``hapfid.paper``) and every table (:mod:`hapfid.tables`)
takes its presentation from here:

* **names and units** -- :data:`QUANTITIES` and :func:`axis_label` (``"ES (N/m)"``), the
  symbols of the paper written as the paper writes them (:func:`symbols`: ``w0`` -> ω0,
  ``w_s*`` -> ω_s*), and table headers from unit-suffixed column names
  (:func:`column_header`: ``B_Ns_per_m`` -> ``"B (N s/m)"``);
* **numbers as people write them** -- :func:`format_number` (``1000``, ``11``, ``0.1``, never
  ``1e+03``) and :func:`format_quantity` (``"1000 rad/s"``, ``"5 ms"``, ``"100 g"``);
* **applicability** -- :func:`applicable` draws a quantity only where it applies (NaN
  elsewhere: a gap, never a zero line) and :func:`sign_runs` finds where a curve is negative
  so that a figure can remark it (:func:`describe_runs`);
* **legend placement** -- :func:`place_legend` puts a legend where it covers no data, or
  beside the axes when every place inside would;
* **text fitting** -- :func:`fit_text` wraps text to a width measured from the font, so that
  titles and footnotes never run off the page.

Only :func:`place_legend` and :func:`fit_text` need matplotlib, imported inside them: the table
writer uses the rest without it.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "QUANTITIES",
    "UNIT_SUFFIXES",
    "Quantity",
    "applicable",
    "axis_label",
    "column_header",
    "describe_runs",
    "fit_text",
    "format_number",
    "format_quantity",
    "footnote",
    "lay_out",
    "number_formatter",
    "place_legend",
    "sign_runs",
    "symbols",
    "text_width_pt",
]


@dataclass(frozen=True)
class Quantity:
    """A quantity as figures name it.

    Attributes
    ----------
    symbol : str
        How it is written (mathtext allowed), e.g. ``"|Z|"``, ``"ES"``.
    unit : str
        Its unit as written in labels (``""`` for none).
    name : str
        Its long name.

    """

    symbol: str
    unit: str
    name: str


#: Quantity key -> how figures write it (symbols and units of the paper, SI).
QUANTITIES: dict[str, Quantity] = {
    "omega": Quantity("frequency ω", "rad/s", "angular frequency"),
    "mag": Quantity("|Z|", "N s/m", "impedance magnitude"),
    "phase": Quantity("phase of Z", "°", "impedance phase"),
    "EDIF": Quantity("EDIF", "N/(m s²)", "effective double-integral feedback"),
    "EIF": Quantity("EIF", "N/(m s)", "effective integral feedback"),
    "ES": Quantity("ES", "N/m", "effective stiffness"),
    "ED": Quantity("ED", "N s/m", "effective damping"),
    "EM": Quantity("EM", "kg", "effective mass"),
    "EJF": Quantity("EJF", "N s³/m", "effective jerk feedback"),
    "ESF": Quantity("ESF", "N s⁴/m", "effective snap feedback"),
    "stiffness": Quantity("stiffness", "N/m", "characterized stiffness"),
    "damping": Quantity("damping", "N s/m", "characterized damping"),
    "delay": Quantity("external delay $t_d$", "ms", "external delay"),
    "cutoff_hz": Quantity("cut-off frequency", "Hz", "low-pass cut-off"),
}


def axis_label(key: str) -> str:
    """``"ES (N/m)"``: the axis label of a quantity of :data:`QUANTITIES`.

    Parameters
    ----------
    key : str
        A key of :data:`QUANTITIES`.

    Returns
    -------
    str
    """
    q = QUANTITIES[key]
    return f"{q.symbol} ({q.unit})" if q.unit else q.symbol


# ---------------------------------------------------------------- symbols and numbers

#: ASCII spellings of the paper's symbols -> mathtext (whole words only).
_SYMBOLS = (
    (re.compile(r"(?<![\w$\\])w_s\*"), r"$\\omega_s^*$"),
    (re.compile(r"(?<![\w$\\])w_N\b"), r"$\\omega_N$"),
    (re.compile(r"(?<![\w$\\])w0\b"), r"$\\omega_0$"),
    (re.compile(r"(?<![\w$\\])w_?bar\b"), r"$\\bar{\\omega}$"),
    (re.compile(r"(?<![\w$\\])t_d\b"), r"$t_d$"),
    (re.compile(r"(?<![\w$\\])tau\b"), r"$\\tau$"),
    (re.compile(r"<<"), "≪"),
    (re.compile(r">>"), "≫"),
    (re.compile(r"(?<![\w~])~(?=\s)"), "≈"),
)


def symbols(text: str) -> str:
    """Write the paper's symbols as the paper does: ``w0`` -> ω0, ``w_s*`` -> ω_s*, ...

    Labels come from scene files and tables written in ASCII (``"w0 = 1 rad/s (<< (b+B)/m)"``);
    figures show ω (mathtext), ≪, ≫ and ≈. Text already in mathtext is left alone.

    Parameters
    ----------
    text : str
        A label.

    Returns
    -------
    str
    """
    if "$" in text:  # already typeset by its author
        return text
    for pattern, repl in _SYMBOLS:
        text = pattern.sub(repl, text)
    return text


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def format_number(value: float, digits: int = 3) -> str:
    """A number as people write it: ``1000``, ``11``, ``0.1``, ``22.4``, ``1.5×10⁻⁶``.

    ``digits`` significant digits, trailing zeros dropped, no exponent for magnitudes from
    0.001 to below 10^6 (an exponent, when needed, as ``×10ⁿ``, never ``1e+03``).

    Parameters
    ----------
    value : float
        The number.
    digits : int
        Significant digits kept.

    Returns
    -------
    str
    """
    value = float(value)
    if not math.isfinite(value):
        return "∞" if value > 0 else ("−∞" if value < 0 else "NaN")
    if value == 0.0:
        return "0"
    if value == round(value) and abs(value) < 1e6:  # a whole number is written whole
        return str(int(round(value))).replace("-", "−")
    exponent = math.floor(math.log10(abs(value)))
    rounded = round(value, digits - 1 - exponent)
    if rounded != 0.0:
        exponent = math.floor(math.log10(abs(rounded)))
    if -3 <= exponent < 6:
        decimals = max(0, digits - 1 - exponent)
        text = f"{rounded:.{decimals}f}"
        if "." in text:
            text = text.rstrip("0").rstrip(".")
        return text.replace("-", "−")
    mantissa = rounded / 10.0**exponent
    m = f"{mantissa:.{digits - 1}f}".rstrip("0").rstrip(".")
    head = "" if m == "1" else f"{m}×"
    return (head + "10" + str(exponent).translate(_SUPERSCRIPT)).replace("-", "−")


#: Units shown in a smaller unit when the value is below one of them.
_SMALLER = {"s": (1e-3, "ms"), "kg": (1e-3, "g")}


def format_quantity(value: float, unit: str, digits: int = 3) -> str:
    """``"1000 rad/s"``, ``"5 ms"`` (from 0.005 s), ``"100 g"`` (from 0.1 kg).

    Parameters
    ----------
    value : float
        The value in ``unit``.
    unit : str
        Its SI unit; ``"s"`` and ``"kg"`` below one are written in ms and g.
    digits : int
        Significant digits.

    Returns
    -------
    str
    """
    if unit in _SMALLER and value != 0.0 and abs(value) < 1.0:
        scale, unit = _SMALLER[unit]
        value = value / scale
    elif unit in _SMALLER and value == 0.0:
        unit = _SMALLER[unit][1]
    return f"{format_number(value, digits)} {unit}".strip()


# ---------------------------------------------------------------- table headers

#: Column-name suffix -> unit (longest first when matched).
UNIT_SUFFIXES: dict[str, str] = {
    "Ns_per_m": "N s/m",
    "N_per_m": "N/m",
    "rad_s": "rad/s",
    "rad_per_s": "rad/s",
    "kg": "kg",
    "g": "g",
    "ms": "ms",
    "s": "s",
    "hz": "Hz",
    "Hz": "Hz",
    "deg": "°",
    "m": "m",
    "N": "N",
    "pct": "%",
    "percent": "%",
}


def column_header(name: str) -> str:
    """A table header from a unit-suffixed column name: ``B_Ns_per_m`` -> ``"B (N s/m)"``.

    The CSV keeps the machine name; Markdown and LaTeX show this one. Dots of nested keys
    are kept (``environment.stiffness_N_per_m`` -> ``"environment.stiffness (N/m)"``); a
    name without a known suffix is returned with underscores as spaces.

    Parameters
    ----------
    name : str
        The column name.

    Returns
    -------
    str
    """
    name = str(name)
    for word, sign in (("plus", "+"), ("minus", "−")):
        name = name.replace(f"_{word}_", f" {sign} ")
    for suffix in sorted(UNIT_SUFFIXES, key=len, reverse=True):
        tail = "_" + suffix
        if name.endswith(tail) and len(name) > len(tail):
            head = name[: -len(tail)].replace("_", " ").strip()
            return f"{head} ({UNIT_SUFFIXES[suffix]})"
    return name.replace("_", " ") if " " not in name else name


# ---------------------------------------------------------------- applicability


def applicable(effective: Any, name: str) -> np.ndarray:
    """The values of effective impedance ``name`` where it applies, NaN elsewhere.

    The paper's convention in every figure: a quantity is drawn only where the phase of Z
    makes it apply (Fig. 2), so a gap, never a zero line, shows where it does not.

    Parameters
    ----------
    effective : EffectiveImpedances
        The effective impedances of a curve.
    name : str
        ``"ES"``, ``"EM"``, ``"EIF"``, ``"EJF"``, ...

    Returns
    -------
    ndarray
    """
    return np.where(effective.applies(name), effective.values[name], np.nan)


def sign_runs(omega: np.ndarray, values: np.ndarray, negative: bool = True
              ) -> list[tuple[float, float]]:
    """Frequency intervals where ``values`` are negative (or positive).

    Parameters
    ----------
    omega : ndarray
        Frequencies (increasing).
    values : ndarray
        Values at ``omega`` (NaN never counts).
    negative : bool
        Look for negative (default) or positive runs.

    Returns
    -------
    list of (float, float)
        ``(start, end)`` frequencies of each run: where the sign changes, interpolated
        between the samples either side (linearly in log frequency), or the band's edge.
    """
    v = np.asarray(values, dtype=float)
    inside = (v < 0) if negative else (v > 0)
    idx = np.flatnonzero(inside)
    if idx.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(idx) > 1)
    starts = np.r_[idx[0], idx[breaks + 1]]
    ends = np.r_[idx[breaks], idx[-1]]
    w = np.asarray(omega, dtype=float)

    def crossing(i: int, j: int) -> float:
        # where the sign changes between samples i and j (linear in log frequency)
        if not (0 <= j < len(v)) or not np.isfinite(v[j]) or v[i] == v[j] or w[i] <= 0:
            return float(w[i])
        t = v[i] / (v[i] - v[j])
        return float(np.exp(np.log(w[i]) + t * (np.log(w[j]) - np.log(w[i]))))

    return [(crossing(s, s - 1), crossing(e, e + 1)) for s, e in zip(starts, ends, strict=True)]


def describe_runs(runs: Sequence[tuple[float, float]], band: tuple[float, float],
                  unit: str = "rad/s") -> str:
    """``"above 702 rad/s"``, ``"below 3 rad/s"``, ``"from 5 to 9 rad/s"`` (joined by commas).

    Parameters
    ----------
    runs : sequence of (float, float)
        Intervals of :func:`sign_runs`.
    band : (float, float)
        The plotted band: a run touching its edge reads "above" / "below".
    unit : str
        Unit of the frequencies.

    Returns
    -------
    str
    """
    lo, hi = band
    parts = []
    for start, end in runs:
        at_lo = start <= lo * (1 + 1e-9)
        at_hi = end >= hi * (1 - 1e-9)
        if at_lo and at_hi:
            parts.append("across the band")
        elif at_hi:
            parts.append(f"above {format_quantity(start, unit)}")
        elif at_lo:
            parts.append(f"below {format_quantity(end, unit)}")
        else:
            parts.append(f"from {format_number(start)} to {format_quantity(end, unit)}")
    return ", ".join(parts)


# ---------------------------------------------------------------- text fitting


def text_width_pt(text: str, fontsize: float) -> float:
    """Width of one line of ``text`` in points at ``fontsize`` (mathtext measured as drawn).

    Parameters
    ----------
    text : str
        One line.
    fontsize : float
        Font size in points.

    Returns
    -------
    float
    """
    from matplotlib.font_manager import FontProperties
    from matplotlib.textpath import TextToPath

    ismath = text.count("$") >= 2 and text.count("$") % 2 == 0
    width, _, _ = TextToPath().get_text_width_height_descent(
        text, FontProperties(size=fontsize), ismath=ismath)
    return float(width)


def _words(line: str) -> list[str]:
    # Split at spaces outside $...$ (mathtext is never broken).
    words, current, in_math = [], "", False
    for ch in line:
        if ch == "$":
            in_math = not in_math
        if ch == " " and not in_math:
            words.append(current)
            current = ""
        else:
            current += ch
    words.append(current)
    return words


def fit_text(text: str, width_pt: float, fontsize: float) -> str:
    """Wrap ``text`` (each of its lines) to ``width_pt`` points at ``fontsize``.

    Lines are measured with the font (:func:`text_width_pt`), not counted in characters, and
    broken only at spaces outside mathtext; a wrapped line's continuation is indented.

    Parameters
    ----------
    text : str
        The text (newlines kept).
    width_pt : float
        Available width in points (e.g. the figure's width times 72, less margins).
    fontsize : float
        Font size in points.

    Returns
    -------
    str
    """
    out = []
    for line in text.split("\n"):
        if text_width_pt(line, fontsize) <= width_pt:
            out.append(line)
            continue
        current = ""
        for word in _words(line):
            trial = f"{current} {word}" if current else word
            if current and text_width_pt(trial, fontsize) > width_pt:
                out.append(current)
                current = "   " + word
            else:
                current = trial
        out.append(current)
    return "\n".join(out)


# ---------------------------------------------------------------- legend placement

def lay_out(fig: Any) -> None:
    """Place ``fig``'s axes where its next draw will, without drawing anything.

    Runs the figure's layout engine (if any) with the canvas's renderer, as a draw does first,
    so that positions, limits and text extents can be measured; the rendering a full
    ``fig.canvas.draw()`` would add costs about a third of a second per figure and is thrown
    away (decision 0141).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    """
    engine = fig.get_layout_engine()
    if engine is not None:
        engine.execute(fig)


_CORNERS = ("upper right", "upper left", "lower left", "lower right", "center right",
            "center left", "upper center", "lower center")


def _data_points(ax: Any) -> np.ndarray:
    """Display coordinates of everything drawn on ``ax`` (lines densified, markers, bars)."""
    points = []
    for line in ax.get_lines():
        xy = line.get_xydata()
        if len(xy) == 0 or not line.get_visible() or line.get_label() == "_nolegend_spine":
            continue
        disp = line.get_transform().transform(np.asarray(xy, float))  # axhline: axes x
        disp = disp[np.all(np.isfinite(disp), axis=1)]
        if len(disp) > 1 and line.get_linestyle() not in ("None", "none", "", " "):
            # densify segments so that a long straight line counts along its length
            fine = [disp[:1]]
            for a, b in zip(disp[:-1], disp[1:], strict=True):
                n = int(min(50, max(1, np.hypot(*(b - a)) / 4.0)))
                fine.append(a + (b - a) * np.linspace(0, 1, n + 1)[1:, None])
            disp = np.concatenate(fine)
        points.append(disp)
    for coll in ax.collections:
        try:
            paths = coll.get_paths()
            offsets = coll.get_offsets()
        except AttributeError:  # pragma: no cover - exotic collections
            continue
        if len(offsets):
            pts = coll.get_offset_transform().transform(np.asarray(offsets, float))
            points.append(pts[np.all(np.isfinite(pts), axis=1)])
        for path in paths:  # error bars, fills
            v = path.vertices
            if len(v) == 0:
                continue
            pts = coll.get_transform().transform(np.asarray(v, float))
            pts = pts[np.all(np.isfinite(pts), axis=1)]
            if len(pts) > 1:
                fine = [pts[:1]]
                for a, b in zip(pts[:-1], pts[1:], strict=True):
                    n = int(min(50, max(1, np.hypot(*(b - a)) / 4.0)))
                    fine.append(a + (b - a) * np.linspace(0, 1, n + 1)[1:, None])
                pts = np.concatenate(fine)
            points.append(pts)
    return np.concatenate(points) if points else np.zeros((0, 2))


def place_legend(ax: Any, handles: Iterable[Any] | None = None,
                 labels: Iterable[str] | None = None, **kwargs: Any) -> Any:
    """Put the legend of ``ax`` where it covers no data, or beside the axes if every place would.

    Each candidate location is tried with the legend drawn at its real size; the first that
    covers none of the axes' data (lines followed along their length, markers, error bars,
    bands) wins, else the legend goes to the right of the axes, outside the data area.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes.
    handles, labels : iterable, optional
        Legend entries (default: the axes' labelled artists).
    **kwargs
        Passed to :meth:`matplotlib.axes.Axes.legend` (``fontsize``, ``ncol``, ...).

    Returns
    -------
    matplotlib.legend.Legend
        The legend (its location chosen).
    """
    if handles is None or labels is None:
        handles, labels = ax.get_legend_handles_labels()
    handles, labels = list(handles), list(labels)
    fig = ax.figure
    renderer = fig.canvas.get_renderer()
    lay_out(fig)  # final layout before measuring
    points = _data_points(ax)
    for loc in _CORNERS:
        legend = ax.legend(handles, labels, loc=loc, **kwargs)
        box = legend.get_window_extent(renderer).padded(2.0)
        inside = ((points[:, 0] >= box.x0) & (points[:, 0] <= box.x1)
                  & (points[:, 1] >= box.y0) & (points[:, 1] <= box.y1))
        if not inside.any():
            return legend
    # Beside the axes, outside the data area (the constrained layout makes room for it).
    legend.remove()
    return ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.02, 1.0),
                     borderaxespad=0.0, frameon=False, **kwargs)


def number_formatter() -> Any:
    """A matplotlib tick formatter writing :func:`format_number` (``0.1``, ``1``, ``100``).

    Returns
    -------
    matplotlib.ticker.FuncFormatter
    """
    from matplotlib.ticker import FuncFormatter

    return FuncFormatter(lambda value, _: format_number(value))


def footnote(fig: Any, text: str, fontsize: float = 6.0, owner: Any = None) -> Any:
    """Print ``text`` under everything else of ``fig``, wrapped to its width, never clipped.

    The figure's constrained layout is told to leave the room the wrapped lines take (so the
    axes shrink instead of the text running off the page).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        A figure with a constrained layout.
    text : str
        The footnote (newlines kept).
    fontsize : float
        Font size in points.
    owner : matplotlib.axes.Axes, optional
        Axes to attach the text to (it is then among ``owner.texts``); default the figure.

    Returns
    -------
    matplotlib.text.Text
    """
    width_pt = fig.get_figwidth() * 72.0
    wrapped = fit_text(text, 0.96 * width_pt, fontsize)
    lines = wrapped.count("\n") + 1
    height = (lines * fontsize * 1.3 + 6.0) / (fig.get_figheight() * 72.0)
    engine = fig.get_layout_engine()
    if engine is not None and hasattr(engine, "set"):
        engine.set(rect=(0.0, height, 1.0, 1.0 - height))
    target = owner if owner is not None else fig
    return target.text(0.02, height - 3.0 / (fig.get_figheight() * 72.0), wrapped,
                       transform=fig.transFigure, fontsize=fontsize, ha="left", va="top",
                       in_layout=False)
