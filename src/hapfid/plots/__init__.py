"""Figures of the paper, one function each, sharing one style (see :mod:`.style`)."""

from .style import STYLE, apply_style, save_figure

__all__ = ["STYLE", "apply_style", "save_figure"]
