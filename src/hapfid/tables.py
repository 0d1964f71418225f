"""Writing tables as CSV, Markdown and LaTeX with one provenance sidecar."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from .provenance import write_sidecar

__all__ = ["write_table"]


def write_table(
    table: pd.DataFrame,
    stem: str | Path,
    provenance: Mapping[str, Any],
    *,
    caption: str = "",
    float_format: str = "{:.4g}",
) -> list[Path]:
    """Write ``stem.csv`` (full precision), ``stem.md`` and ``stem.tex`` plus the sidecar.

    Parameters
    ----------
    table : DataFrame
        The table as the paper lays it out (index ignored).
    stem : path
        Output path without suffix, e.g. ``results/0.1.0/table1_optimal_mbk``.
    provenance : mapping
        Provenance record (see :func:`hapfid.provenance.provenance_record`).
    caption : str
        Caption for the LaTeX table and a heading line for the Markdown.
    float_format : str
        Format of floats in the Markdown and LaTeX renderings.

    """
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    csv, md, tex = (stem.with_suffix(s) for s in (".csv", ".md", ".tex"))
    table.to_csv(csv, index=False, float_format="%.10g", lineterminator="\n")
    shown = table.map(lambda v: float_format.format(v) if isinstance(v, float) else v)
    header = f"{caption}\n\n" if caption else ""
    md.write_text(header + _markdown(shown) + "\n")
    latex = shown.to_latex(index=False, caption=caption or None, escape=True)
    tex.write_text(latex)
    sidecar = write_sidecar(stem, provenance, [csv, md, tex])
    return [csv, md, tex, sidecar]


def _markdown(df: pd.DataFrame) -> str:
    # No tabulate dependency: a plain pipe table.
    cols = [str(c) for c in df.columns]
    rows = [[str(v) for v in row] for row in df.itertuples(index=False)]
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)
