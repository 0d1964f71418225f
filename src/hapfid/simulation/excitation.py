"""The exogenous force: white noise, chirp, sine or multisine, one value per sample."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["MULTISINE_TONES", "excitation_force"]

#: Number of log-spaced tones of a multisine.
MULTISINE_TONES = 20


def excitation_force(
    spec: Mapping[str, Any],
    n_samples: int,
    sample_period_s: float,
    rng: np.random.Generator,
    band_limited: bool = False,
) -> np.ndarray:
    """The excitation sequence ``f_k`` (N), held by the zero-order hold over each sample.

    Parameters
    ----------
    spec : mapping
        A scene's ``excitation`` (defaults filled in).
    n_samples : int
        Number of samples.
    sample_period_s : float
        T in s.
    rng : numpy.random.Generator
        Draws the noise (and the multisine phases).
    band_limited : bool
        White noise only: low-pass it at ``f_stop_hz`` (4th-order Butterworth, zero phase)
        and rescale to the RMS amplitude. The scene asks for it by naming ``f_stop_hz``.

    Returns
    -------
    ndarray
        ``n_samples`` forces in N.

    Notes
    -----
    Where the paper is silent (docs/decisions/0005): white noise is Gaussian with RMS
    ``amplitude_N``, one independent value per sample (flat up to the Nyquist frequency);
    the chirp is logarithmic (equal time per decade, so the low end of 0.1-25 Hz is excited
    as long as the high end) with peak ``amplitude_N`` and zero initial force, or, with
    ``phase: random``, an initial phase drawn from ``rng`` (each run its own chirp); the
    multisine has ``MULTISINE_TONES`` log-spaced tones on the run's DFT grid with random
    phases, RMS ``amplitude_N``.

    """
    kind = spec["type"]
    amp = float(spec["amplitude_N"])
    t = np.arange(n_samples) * sample_period_s
    if kind == "white_noise":
        f = rng.standard_normal(n_samples)
        if band_limited:
            from scipy import signal  # 0.55 s to import: only where used (decision 0141)

            sos = signal.butter(4, spec["f_stop_hz"], fs=1.0 / sample_period_s, output="sos")
            f = signal.sosfiltfilt(sos, f)
        return amp * f / np.sqrt(np.mean(f * f))
    if kind == "chirp":
        duration = n_samples * sample_period_s
        phi = -90.0 if spec.get("phase", "zero") == "zero" else rng.uniform(0.0, 360.0)
        from scipy import signal

        return amp * signal.chirp(
            t, spec["f_start_hz"], duration, spec["f_stop_hz"], method="logarithmic", phi=phi
        )
    if kind == "sine":
        return amp * np.sin(2 * np.pi * spec["frequency_hz"] * t)
    if kind == "multisine":
        df = 1.0 / (n_samples * sample_period_s)
        bins = np.unique(
            np.round(np.geomspace(spec["f_start_hz"], spec["f_stop_hz"], MULTISINE_TONES) / df)
        )
        bins = bins[bins >= 1]
        phases = rng.uniform(0, 2 * np.pi, bins.size)
        f = np.sin(2 * np.pi * df * np.outer(t, bins) + phases).sum(axis=1)
        return amp * f / np.sqrt(np.mean(f * f))
    raise ValueError(f"excitation.type {kind!r} is not one of white_noise, chirp, sine, multisine")
