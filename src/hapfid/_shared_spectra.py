"""FFTs of one capture shared between the estimates made of it in a block of code.

Comparing estimator choices on the same capture (method, ``motion``, ``align``: the sec. 6.1
table) repeats the same transforms: every Welch choice takes the same segment FFTs, every
smoothed choice the same whole-record FFTs, and the choices of one ``align`` (or one
``motion``) the same force (or motion) terms. Inside ``with shared_spectra():`` the estimator
keeps them, keyed by the capture's content (a BLAKE2 digest of its force and position) and by
what was transformed, so an estimate is the same numbers, bit for bit, computed once. Outside
such a block nothing is kept. The cache belongs to the block's thread (a context variable) and
is dropped when the block ends: open one block per capture to bound its memory (124 MB
after the twelve choices of the sec. 6.1 table on a 120 s capture at 1 kHz). A capture object
is validated once per block, so it must not be changed inside one.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Hashable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from typing import Any, TypeVar

import numpy as np

from ._series import Series

__all__ = ["shared", "shared_series", "shared_spectra"]

T = TypeVar("T")
_CACHE: ContextVar[dict | None] = ContextVar("hapfid_shared_spectra", default=None)


@contextmanager
def shared_spectra() -> Iterator[None]:
    """Within the block, estimates of the same capture compute each of its FFTs once.

    Yields
    ------
    None
    """
    token = _CACHE.set({})
    try:
        yield
    finally:
        _CACHE.reset(token)


def shared(series: Series, key: Hashable, compute: Callable[[], T]) -> T:
    """``compute()``, or what it gave for this capture and ``key`` earlier in the block.

    Parameters
    ----------
    series : Series
        The capture the value is derived from (identified by its content).
    key : hashable
        What is computed (e.g. ``("welch_segments", L)``).
    compute : callable
        Computes the value; its arrays are made read-only when kept.

    Returns
    -------
    object
        The value.
    """
    cache = _CACHE.get()
    if cache is None:
        return compute()
    full = (_digest(cache, series), key)
    if full not in cache:
        cache[full] = _read_only(compute())
    return cache[full]


def shared_series(capture: Any, key: Hashable, compute: Callable[[], Series]) -> Series:
    """``compute()``: the validated :class:`Series` of ``capture``, once per block.

    Every estimate of one capture object in a block then reads the same ``Series`` (validated
    once, its content digested once). Keyed by the object itself (kept for the block, so
    that its id is not reused) and ``key`` (what was read: the force column).

    Parameters
    ----------
    capture : object
        The capture as the caller passed it (a DataFrame or a ``Capture``).
    key : hashable
        What is read from it.
    compute : callable
        Validates and converts it.

    Returns
    -------
    Series
        The capture's series.
    """
    cache = _CACHE.get()
    if cache is None:
        return compute()
    known = cache.setdefault("captures", {})
    full = (id(capture), key)
    if full not in known:
        known[full] = (capture, compute())
    return known[full][1]


def _digest(cache: dict, series: Series) -> tuple:
    # once per Series object (kept, so that its id is not reused within the block)
    known = cache.setdefault("series", {})
    if id(series) not in known:
        h = hashlib.blake2b(digest_size=16)
        for a in (series.force_N, series.position_m):
            h.update(np.ascontiguousarray(a, dtype=float).data)
        known[id(series)] = (series, (h.digest(), series.n, series.sample_period_s))
    return known[id(series)][1]


def _read_only(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        value.flags.writeable = False
    elif isinstance(value, tuple | list):
        for v in value:
            _read_only(v)
    return value
