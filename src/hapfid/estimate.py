"""Closed-loop impedance from a capture: the frequency-response estimate of paper section 6.1.

The display's input is the exogenous force ``F_k`` (held over ``[t_k, t_{k+1})``, like the
actuator's), its output the sampled position ``x_k``. Four estimators are offered:

``method="welch"`` (default; the estimate at the data's limit)
    Segment-averaged H1 (Welch): Hann-tapered segments with 50 % overlap, each mean-removed,
    ``G = <M F*> / <|F|^2>`` averaged over the segments, ``Z`` from ``1/G``. The segment
    length is chosen from the capture and its excitation, per frequency: a few octave-spaced
    lengths are computed; a frequency may use those whose bin spacing is at most
    ``w / RELATIVE_RESOLUTION`` and takes a shorter one (more segments averaged) only where its
    stated mean-square error -- variance plus squared resolution bias, averaged over 9 bins --
    is below ``LEVEL_GAIN`` of the longer one's: noise-dominated captures gain averages at high
    frequency, leakage-dominated (noise-free) ones keep the long segments. The longest length
    gives 8 half-overlapped segments (MATLAB ``tfestimate``'s segmentation) or resolves the
    lowest excited or requested frequency to ``RELATIVE_RESOLUTION`` bins, whichever is
    shorter. Lengths are FFT-friendly (decision 0133): the longest is rounded up to a
    5-smooth number (``2^a 3^b 5^c``) where that still gives 8 segments, else it stays at the
    8-segment length (tfestimate's); the shorter ones are it halved 1, 2, 3, ... times, each
    rounded up to a 5-smooth number, down to ``MIN_SEGMENT_SAMPLES``. The taper
    is what the untapered single-record estimates lack: the leakage of the record's start and
    end (transient, drift) no longer spreads over the low-frequency bins, where ED is a small
    real part of a large spring impedance. ``window_points`` is not used.

``method="h1"`` (a smoothed single-record DFT; MATLAB's ``etfe``)
    Cross- and auto-spectra of the whole (untapered) record smoothed over ``window_points``
    bins with a Hamming window, circularly over the two-sided spectrum (the DC bin, which
    carries the position offset and drift, is given no weight), ``G = <M F*> / <|F|^2>``.

``method="paper"`` (the paper's ratio method, kept for the reproduction)
    ``"ratio"`` is the same estimator under its former name. Raw ratios ``R_k = F_k / M_k``
    (``M`` = position or velocity) smoothed in the complex domain with the same Hamming
    window, ``R = sum w_k R_k``. A bin where ``|M_k|`` is small (noise, leakage, a notch)
    enters with an unbounded ratio, so the estimate degrades fast
    with noise.

What is smoothed (``motion``)
    ``"position"`` (default): ``F/X``, the dynamic stiffness ``K - m w^2 + j w (b + B) + ...``,
    which is smooth at every frequency (a polynomial for an ideal spring-damper), so a window of
    many bins costs almost no bias, and ``Z = (F/X) / (j w)``. ``"velocity"``: ``F/V = Z``
    directly; it has the spring's ``K / (j w)`` singularity, and smoothing it over a window
    several rad/s wide biases ES badly at low frequency (measured in the benchmark and tests).

Alignment of the held force (``align``)
    ``"zoh"`` (default): the force the display actually receives at frequency ``w`` is the held
    sequence's spectrum times the zero-order hold, ``F(w) e^{-j w T / 2} sinc(w T / 2)``
    (:func:`zoh_response`). With it the estimate is the impedance a continuous force sees,
    comparable with ``closed_loop_impedance(scene, w)`` (continuous model) and with the hybrid
    model for ``human_force="continuous"``. ``"samples"``: the raw ratio of the sequences,
    which is the hybrid model with ``human_force="held"``; ignoring the hold in this way reads
    about ``K T / 2`` of extra damping at low frequency (the held force leads the motion by half
    a sample relative to a continuous one). :func:`hapfid.identify_mbk` aligns force and motion
    the same way in the time domain.

What was excited: broadband or lines
    The force's own spectrum decides. When 99.9 % of the force power of the whole record sits
    in a few DFT bins (at most ``max(4, n / 500)``: a sine, a multisine) the excitation is a
    set of *lines*: the local maxima of the force periodogram within ``line_floor_db`` of the
    strongest. Only those frequencies can be trusted; they are added to the output grid
    (``omega`` then holds the requested grid and the lines), and ``method="welch"`` estimates
    them from the whole record's DFT (``G = X_k / F_k``, no taper: tones on the record's grid
    do not leak), with the noise measured in the neighbouring unexcited bins
    (``LINE_NOISE_BINS`` on each side). A broadband force is *excited* where its averaged
    spectrum is within ``force_floor_db`` of its peak.

Error band and trust
    The standard error of the estimate is the local least-squares one (H1 and Welch: the
    residual power ``<|M|^2> (1 - coherence)`` propagated through the fit over the equivalent
    number of independent averages -- for overlapped Hann segments ``K / (1 + 2 sum (1 - l/K)
    rho_l^2)``; ratio: the weighted scatter of the raw ratios in the window). The complex
    error is taken as circular: Re Z and Im Z (and so every effective impedance, a projection
    of Z) have the same standard error ``se``. For ``"welch"`` the residual power is unbiased
    (``n / (n - 1)``) and ``se`` is stated on the normal scale: it is scaled by
    ``t_{0.975, dof} / z_{0.975}`` with ``dof = 2 (n_eff - 1)``, so that ``Z +- 1.96 se`` is the
    95 % band with few averages too (the factor is at most 1.1 for 8 segments). Between bins the
    estimate averages two neighbours, whose errors correlate by ``rho`` measured from the
    segments' error terms ``(M - G F) F*`` (4/9 for white noise through the taper, about 0 for
    the taper's own leakage on a noise-free capture), so its error is smaller by
    ``(1 - f)^2 + f^2 + 2 f (1 - f) rho``.

    A sweep (the force's power at ``w`` sits in few segments: their participation ratio is
    below ``SWEPT_SHARE``) adds the taper's lag bias: windowing the output of a causal system
    is not windowing its input, ``w x = h * (w f) + (t h) * (w' f) + (t^2 h / 2) * (w'' f) + ...``,
    so ``H1 = G + j G' c1 - G'' c2 / 2`` with ``c_i = <F_(w^(i)) F_w*> / <|F_w|^2>`` computed
    from the force alone. For a stationary force ``c_i`` is as random as the noise and already
    in the residual; for a sweep it is the same in every run. There the leading term
    ``|j G' c1 - G'' c2 / 2|`` (``G'``, ``G''`` from a local quadratic over
    ``DERIVATIVE_BINS`` bins on each side) is added to the band's half-width where it exceeds
    the noise band (``se`` holds it), and the frequency keeps the longest segments. A capture
    that is a sweep as a whole (at least ``SWEEP_RECORD_SHARE`` of its excited frequencies
    swept) has no taper where it can be helped: at its swept frequencies the local polynomial
    method on the whole record's DFT (:mod:`hapfid._sweep`, decision 0134) replaces the
    segment-averaged estimate wherever the force excites the method's window, the record's
    transient can be told from the response and its model holds (narrower windows and the
    segment-averaged estimate agree with it, :mod:`hapfid._sweep_check`);
    ``settings["sweep"]`` is then ``"local_polynomial"`` (else None).

    What the band does not hold: the resolution bias of a resonance too sharp for the
    segments. A Hann segment averages ``G`` over a spectral window whose second moment is
    1/3 bin^2, so ``E[G] - G = G'' dw^2 / 6``; ``"welch"`` estimates it from the second
    difference of neighbouring bins and counts it in the choice of segment length (not in
    ``se``). A resonance of half-power width ``2 zeta w_n`` needs segments whose bins are a
    small fraction of it: measured on a 6 s capture of the Fig. 7 display (zeta = 0.25,
    bins 4.7 rad/s wide) the band held the truth at the resonance in 43 % of runs, against
    0.9-1.0 elsewhere; at 120 s (bins 0.24 rad/s) the bias is negligible.

    A frequency is ``trusted`` when every test passes; :attr:`FrequencyResponse.untrusted_why`
    holds, per frequency, the bits of the tests that failed (:data:`TRUST_REASONS`,
    :meth:`FrequencyResponse.why`): ``not_excited`` (outside the force's band or not one of its
    lines), ``low_coherence`` (below ``min_coherence``), ``above_nyquist_fraction`` (above
    ``nyquist_fraction`` of the Nyquist frequency), ``outside_band`` (outside ``band_rad_s``),
    ``below_resolution`` (within 2 bins of DC for the longest segment, where the taper's main
    lobe reaches the drift), ``not_finite`` (Z or its error could not be computed, e.g. no
    force at all there). A trusted frequency never holds NaN.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
import pandas as pd

from ._frames import frame as _frame
from ._frames import quantity, summary_html
from ._series import Series, as_series
from ._shared_spectra import shared, shared_series, shared_spectra
from ._sweep import local_polynomial
from ._sweep_check import check_local_polynomial
from .exceptions import EstimationError
from .theory.effective import ORDERS, EffectiveImpedances, effective_impedances

__all__ = [
    "Align",
    "EstimationError",
    "FrequencyResponse",
    "LINE_NOISE_BINS",
    "Method",
    "Motion",
    "RELATIVE_RESOLUTION",
    "SWEEP_RECORD_SHARE",
    "SWEPT_SHARE",
    "TAPER_BOUND",
    "TRUST_REASONS",
    "combine_responses",
    "estimate_impedance",
    "excited_lines",
    "shared_spectra",
    "zoh_response",
]

Method = Literal["welch", "h1", "ratio", "paper"]
Motion = Literal["position", "velocity"]
Align = Literal["zoh", "samples"]
_ORDER_BY_NAME = {name: n for n, (name, _, _) in ORDERS.items()}

#: Shortest capture, in smoothing windows: the window may span at most 1/8 of the bins.
MIN_WINDOWS = 8
#: Welch: a frequency ``w`` takes the shortest segment whose bin spacing is <= w / this.
RELATIVE_RESOLUTION = 32
#: Welch: the longest segment gives at least this many half-overlapped segments.
MIN_SEGMENTS = 8
#: Welch: a shorter segment is used where its stated variance is below this fraction of the
#: longer one's.
LEVEL_GAIN = 0.7
#: Correlation of the H1 errors of neighbouring bins of Hann-tapered segments: the product
#: of the neighbours' Fourier-coefficient correlations of force and of noise, (-2/3)^2.
HANN_BIN_CORRELATION = 4.0 / 9.0
#: Welch: shortest segment length in samples.
MIN_SEGMENT_SAMPLES = 64
#: Welch: the measured taper-lag bias enters the band as this multiple of its leading term.
TAPER_BOUND = 2.0
#: Welch: a frequency is swept where the segments' participation ratio in its force power is
#: below this (stationary forces ~0.8, a sweep ~2 / segments).
SWEPT_SHARE = 0.5
#: Welch: a capture is a sweep, estimated by the local polynomial method where swept
#: (decision 0134), when at least this share of its excited frequencies is swept.
SWEEP_RECORD_SHARE = 0.5
#: Welch: bins on each side of the local quadratic fit giving G' and G'' for the lag term.
DERIVATIVE_BINS = 3
#: Line excitations: unexcited bins on each side of a line used to measure the noise.
LINE_NOISE_BINS = 8

#: Bit -> reason a frequency is not trusted (see :attr:`FrequencyResponse.untrusted_why`).
TRUST_REASONS = {
    1: "not_excited",
    2: "low_coherence",
    4: "above_nyquist_fraction",
    8: "outside_band",
    16: "below_resolution",
    32: "not_finite",
}
_BIT = {name: bit for bit, name in TRUST_REASONS.items()}


def zoh_response(omega: np.ndarray | float, sample_period_s: float) -> np.ndarray:
    """Frequency response of the zero-order hold, ``e^{-j w T/2} sinc(w T / 2)``.

    Multiplying the spectrum of a held sequence by it gives the spectrum of the continuous
    (staircase) signal at baseband, per sample (the factor ``T`` of the hold is left out).

    Parameters
    ----------
    omega : array_like
        Angular frequency in rad/s.
    sample_period_s : float
        Hold period T in s.

    Returns
    -------
    ndarray of complex

    """
    wT = np.asarray(omega, dtype=float) * sample_period_s
    return np.exp(-0.5j * wT) * np.sinc(wT / (2.0 * np.pi))


@dataclass(frozen=True, repr=False)
class FrequencyResponse:
    """An impedance estimated from data, with its error band and where to trust it.

    Attributes
    ----------
    omega : ndarray
        Angular frequencies in rad/s (increasing, positive).
    Z : ndarray of complex
        Estimated closed-loop impedance ``F / V`` in N s/m.
    se : ndarray
        Standard error of Re Z and of Im Z (circular complex error), N s/m.
    coherence : ndarray
        Magnitude-squared coherence of force and motion, in [0, 1].
    trusted : ndarray of bool
        Frequencies where the estimate is trustworthy (see the module docstring).
    n_averages : float
        Equivalent number of averaged bins of the smoothing window, ``1 / sum(w^2)``.
    settings : dict
        Method, motion, alignment, window, sample period, duration, confidence and the trust
        thresholds used (for provenance).
    untrusted_why : ndarray of int, optional
        Per frequency, the bits of :data:`TRUST_REASONS` whose test failed (0 where trusted);
        read them with :meth:`why`. ``None`` for estimates made before it existed.

    """

    omega: np.ndarray
    Z: np.ndarray
    se: np.ndarray
    coherence: np.ndarray
    trusted: np.ndarray
    n_averages: float
    settings: dict[str, Any] = field(default_factory=dict)
    untrusted_why: np.ndarray | None = None

    def why(self, index: int | None = None) -> list[str] | list[list[str]]:
        """Why a frequency is not trusted: the names of its failed tests (empty if trusted).

        Parameters
        ----------
        index : int, optional
            One frequency's index; default every frequency.

        Returns
        -------
        list of str, or list of lists of str

        """
        codes = (
            np.where(self.trusted, 0, _BIT["not_excited"])
            if self.untrusted_why is None else np.asarray(self.untrusted_why, dtype=np.int64)
        )
        names = lambda c: [n for bit, n in TRUST_REASONS.items() if int(c) & bit]  # noqa: E731
        if index is not None:
            return names(codes[index])
        return [names(c) for c in codes]

    @property
    def confidence(self) -> float:
        """Two-sided confidence level of :meth:`band` (default 0.95)."""
        return float(self.settings.get("confidence", 0.95))

    @property
    def z_score(self) -> float:
        """Half-width of the confidence band in standard errors (1.96 for 95 %)."""
        from scipy import special

        return float(special.ndtri(0.5 + self.confidence / 2.0))

    def effective(self) -> EffectiveImpedances:
        """Effective impedances of the estimate, by the same definitions as theory."""
        return effective_impedances(self.Z, self.omega, phase_rad=_data_phase(self))

    def effective_se(self, name: str) -> np.ndarray:
        """Standard error of effective impedance ``name`` (``"ES"``, ``"ED"``, ...).

        Parameters
        ----------
        name : str
            An effective impedance: ``"ES"``, ``"ED"``, ``"EM"``, ``"EIF"``, ``"EJF"``, ...

        """
        order = _ORDER_BY_NAME[name]
        return self.se / self.omega ** (order - 1)

    def band(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Confidence band ``(lower, upper)`` of effective impedance ``name``.

        Parameters
        ----------
        name : str
            An effective impedance: ``"ES"``, ``"ED"``, ``"EM"``, ``"EIF"``, ``"EJF"``, ...

        """
        value = self.effective().values[name]
        half = self.z_score * self.effective_se(name)
        return value - half, value + half

    #: Unit of each column of :meth:`to_frame` (``""``: dimensionless; None: flags, text).
    FRAME_UNITS: ClassVar[dict[str, str | None]] = {
        "omega_rad_s": "rad/s", "Z_re_Ns_per_m": "N s/m", "Z_im_Ns_per_m": "N s/m",
        "se_Ns_per_m": "N s/m", "coherence": "", "trusted": None, "phase_deg": "deg",
        "ES": "N/m", "ES_se": "N/m", "ED": "N s/m", "ED_se": "N s/m", "EM": "kg",
        "EM_se": "kg", "untrusted_why": None, "why": None,
    }

    def to_frame(self) -> pd.DataFrame:
        """The estimate as a table: frequency, Z, its error, coherence, trust, ES, ED, EM.

        Returns
        -------
        pandas.DataFrame
            One row per frequency. Units are in the column names where they fit
            (``omega_rad_s``, ``Z_re_Ns_per_m``) and, for every column, in
            ``frame.attrs["units"]`` (``ES``: N/m, ``ED``: N s/m, ``EM``: kg, their ``*_se``
            alike); ``frame.attrs["settings"]`` holds :attr:`settings`. pandas writes the
            attrs into a parquet file, so ``FrequencyResponse.from_frame(pd.read_parquet(p))``
            gives this estimate back exactly.

        """
        eff = self.effective()
        columns: dict[str, Any] = {
            "omega_rad_s": self.omega,
            "Z_re_Ns_per_m": self.Z.real,
            "Z_im_Ns_per_m": self.Z.imag,
            "se_Ns_per_m": self.se,
            "coherence": self.coherence,
            "trusted": self.trusted,
            "phase_deg": eff.phase_deg,
        }
        for name in ("ES", "ED", "EM"):
            columns[name] = eff.values[name]
            columns[f"{name}_se"] = self.effective_se(name)
        if self.untrusted_why is not None:
            columns["untrusted_why"] = np.asarray(self.untrusted_why, dtype=np.int64)
            columns["why"] = [",".join(w) for w in self.why()]
        return _frame(columns, self.FRAME_UNITS,
                     settings={**self.settings, "n_averages": self.n_averages})

    @classmethod
    def from_frame(cls, frame: pd.DataFrame,
                   settings: dict[str, Any] | None = None) -> FrequencyResponse:
        """Rebuild an estimate from :meth:`to_frame` output (e.g. read from parquet).

        Parameters
        ----------
        frame : pandas.DataFrame
            The table :meth:`to_frame` wrote (one row per frequency).
        settings : dict, optional
            The estimator settings stored beside it (method, window, alignment, ...);
            default ``frame.attrs["settings"]`` (what :meth:`to_frame` put there).

        """
        if settings is None:
            settings = dict(frame.attrs.get("settings", {}))
        return cls(
            omega=frame["omega_rad_s"].to_numpy(float),
            Z=frame["Z_re_Ns_per_m"].to_numpy(float) + 1j * frame["Z_im_Ns_per_m"].to_numpy(),
            se=frame["se_Ns_per_m"].to_numpy(float),
            coherence=frame["coherence"].to_numpy(float),
            trusted=frame["trusted"].to_numpy(bool),
            n_averages=float(settings.get("n_averages", np.nan)),
            settings=dict(settings),
            untrusted_why=(frame["untrusted_why"].to_numpy(np.int64)
                           if "untrusted_why" in frame else None),
        )

    def to_control(self, trusted_only: bool = True) -> Any:
        """The estimate as a python-control ``FrequencyResponseData`` (the ``control`` extra).

        Parameters
        ----------
        trusted_only : bool
            Keep only the trusted frequencies (default; elsewhere the estimate may be NaN or
            meaningless). With False every frequency is kept.

        Returns
        -------
        control.FrequencyResponseData
            Z in N s/m (input ``v`` in m/s, output ``f`` in N) at :attr:`omega` in rad/s;
            compare it with :func:`hapfid.theory.impedance_frd` of the scene.

        Raises
        ------
        EstimationError
            ``trusted_only`` and no frequency is trusted.

        """
        from .theory.control_systems import import_control, system_name

        control = import_control()
        keep = self.trusted if trusted_only else np.ones(self.omega.size, dtype=bool)
        if not np.any(keep):
            raise EstimationError(
                f"{self.settings.get('source', 'the estimate')}: no frequency is trusted "
                "(see FrequencyResponse.why); pass trusted_only=False to keep them all"
            )
        name = Path(str(self.settings.get("source", "estimate"))).name
        return control.frd(self.Z[keep], self.omega[keep], inputs="v", outputs="f",
                           name=system_name(f"Z estimate ({name})"))

    def _summary(self) -> list[tuple[str, str]]:
        w, trusted = self.omega, np.asarray(self.trusted, dtype=bool)
        rows = [("frequencies", f"{w.size}, {quantity(w.min() if w.size else None)}-"
                 f"{quantity(w.max() if w.size else None, 'rad/s')}")]
        if trusted.any():
            rows.append(("trusted", f"{int(trusted.sum())}, {quantity(w[trusted].min())}-"
                         f"{quantity(w[trusted].max(), 'rad/s')}"))
        else:
            rows.append(("trusted", "none"))
        s = self.settings
        rows.append(("method", f"{s.get('method', '?')} (motion {s.get('motion', '?')}, "
                     f"align {s.get('align', '?')})"))
        if "duration_s" in s:
            rows.append(("capture", f"{quantity(s['duration_s'], 's')} at T = "
                         f"{quantity(s.get('sample_period_s'), 's')}"))
        if trusted.any():
            rows.append(("median coherence (trusted)",
                         quantity(float(np.median(self.coherence[trusted])), "", 3)))
        return rows

    def __repr__(self) -> str:
        return "FrequencyResponse(" + "; ".join(f"{k} {v}" for k, v in self._summary()) + ")"

    def _repr_html_(self) -> str:
        return summary_html("FrequencyResponse (impedance estimate)", self._summary())


def estimate_impedance(
    capture: Any,
    *,
    method: Method = "welch",
    motion: Motion = "position",
    align: Align = "zoh",
    window_points: int = 200,
    omega: np.ndarray | None = None,
    band_rad_s: tuple[float, float] | None = None,
    min_coherence: float = 0.9,
    force_floor_db: float = -30.0,
    nyquist_fraction: float = 0.5,
    confidence: float = 0.95,
    force_column: str = "force_exogenous_N",
    segment_s: float | None = None,
    line_floor_db: float = -30.0,
) -> FrequencyResponse:
    """Estimate a display's closed-loop impedance from one capture (paper section 6.1).

    Parameters
    ----------
    capture : DataFrame
        A capture log (:func:`hapfid.capture.logs.read_capture`): ``time_s``, ``seq``,
        ``position_m``, the force column, optionally ``flags``. Must be gap-free and unflagged.
    method : {"welch", "h1", "paper", "ratio"}
        Segment-averaged Hann H1 (default), the smoothed single-record H1, or the paper's
        smoothed raw ratio (``"ratio"`` is its former name); see the module docstring.
    motion : {"position", "velocity"}
        Smooth ``F/X`` (default) or ``F/V``.
    align : {"zoh", "samples"}
        Account for the zero-order hold of the force (default) or take the sequences as they are.
    window_points : int
        ``"h1"``/``"paper"``: length of the Hamming smoothing window in DFT bins (paper: 200),
        rounded up to odd so that it is centred on a bin. Not used by ``"welch"``.
    omega : ndarray, optional
        Frequencies (rad/s) to report the estimate at, interpolated between the estimate's
        bins (it varies slowly over a bin). Default: every bin below Nyquist (``"welch"``:
        of its longest segment). The lines of a line excitation are added to it.
    band_rad_s : (float, float), optional
        Only frequencies in this band can be trusted (e.g. the scene's analysis band);
        ``"welch"`` also needs to resolve no frequency below it.
    min_coherence, force_floor_db, nyquist_fraction : float
        Trust thresholds (see the module docstring).
    confidence : float
        Level of the confidence band returned by :meth:`FrequencyResponse.band`.
    force_column : str
        The force column (default the exogenous force, the closed-loop display's input).
    segment_s : float, optional
        ``"welch"``: the longest segment in s, instead of the automatic choice; rounded up to
        a 5-smooth number of samples (at most the capture's).
    line_floor_db : float
        A line excitation's lines are the force periodogram's local maxima within this of
        its strongest.

    Returns
    -------
    FrequencyResponse

    Raises
    ------
    EstimationError
        When the capture is too short for the window, shows no motion, or no frequency is
        trustworthy (too noisy, or the excitation misses the band); also for gaps, flagged
        samples and missing columns (:class:`hapfid.CaptureError`).

    """
    _check_choice("method", method, ("welch", "h1", "ratio", "paper"))
    _check_choice("motion", motion, ("position", "velocity"))
    _check_choice("align", align, ("zoh", "samples"))
    series = shared_series(capture, force_column,
                           lambda: as_series(capture, force_column=force_column))
    T = series.sample_period_s
    if not np.any(np.abs(np.diff(series.position_m)) > 0):
        raise EstimationError(f"{series.name}: position_m never moves; nothing to estimate")
    line_bins = shared(series, ("lines", line_floor_db),
                       lambda: excited_lines(series.force_N, T, floor_db=line_floor_db))
    line_omega = (
        None if line_bins is None else 2.0 * np.pi * line_bins / (series.n * T)
    )
    target = _target_grid(omega, line_omega, series)
    L = int(window_points) | 1
    if method == "welch":
        values = _welch_estimate(
            series, motion, align, target, band_rad_s, line_bins, segment_s,
            force_floor_db, confidence,
        )
        omega_out = values["omega"]
        n_averages = values["n_averages"]
        extra = {"segments_s": values["segments_s"], "sweep": values["sweep"]}
    else:
        if L < 3:
            raise EstimationError(f"window_points = {window_points}: use at least 3 bins")
        if series.n < MIN_WINDOWS * L:
            raise EstimationError(
                f"{series.name}: {series.n} samples ({series.duration_s:.3g} s) is too short "
                f"for a {L}-bin smoothing window (needs {MIN_WINDOWS * L} samples, "
                f"{MIN_WINDOWS * L * T:.3g} s): record longer or use "
                f"window_points <= {series.n // MIN_WINDOWS}"
            )
        spectra = _smoothed_spectra(series, L, "ratio" if method == "paper" else method,
                                    motion, align)
        omega_out, values = _on_grid(spectra, target)
        values["excited"] = values["S_ff"] >= values["S_ff_peak"] * 10.0 ** (force_floor_db / 10)
        values["resolved"] = np.ones(omega_out.size, bool)
        n_averages = spectra["n_averages"]
        extra = {}
    if line_omega is not None:
        values["excited"] = _on_lines(omega_out, line_omega)
    why = np.zeros(omega_out.size, dtype=np.int64)
    why |= np.where(values["excited"], 0, _BIT["not_excited"])
    why |= np.where(values["coherence"] >= min_coherence, 0, _BIT["low_coherence"])
    why |= np.where(omega_out <= nyquist_fraction * np.pi / T, 0, _BIT["above_nyquist_fraction"])
    if band_rad_s is not None:
        inside = (omega_out >= band_rad_s[0]) & (omega_out <= band_rad_s[1])
        why |= np.where(inside, 0, _BIT["outside_band"])
    why |= np.where(values["resolved"], 0, _BIT["below_resolution"])
    finite = np.isfinite(values["Z"]) & np.isfinite(values["se"])
    why |= np.where(finite, 0, _BIT["not_finite"])
    trusted = why == 0
    if not np.any(trusted):
        where = f"in [{band_rad_s[0]:g}, {band_rad_s[1]:g}] rad/s" if band_rad_s else ""
        raise EstimationError(
            f"{series.name}: no trustworthy frequency {where}: coherence reaches "
            f"{np.nanmax(values['coherence']):.3g} (needs {min_coherence}) where the force "
            "excites the display: the capture is too noisy or the excitation misses the band; "
            "record longer, raise excitation.amplitude_N, or widen window_points"
        )
    settings = {
        "method": method, "motion": motion, "align": align,
        "window_points": None if method == "welch" else L,
        "sample_period_s": T, "duration_s": series.duration_s, "confidence": confidence,
        "min_coherence": min_coherence, "force_floor_db": force_floor_db,
        "nyquist_fraction": nyquist_fraction, "n_averages": n_averages,
        "excitation": "broadband" if line_omega is None else "lines",
        "n_lines": 0 if line_omega is None else int(line_omega.size),
        "source": series.name, **extra,
    }
    return FrequencyResponse(
        omega=omega_out,
        Z=values["Z"],
        se=values["se"],
        coherence=np.nan_to_num(values["coherence"]),
        trusted=trusted,
        n_averages=n_averages,
        settings=settings,
        untrusted_why=why,
    )


def excited_lines(
    force_N: np.ndarray, sample_period_s: float, *, floor_db: float = -30.0
) -> np.ndarray | None:
    """The DFT bins of a line excitation (sine, multisine), or ``None`` for a broadband one.

    The excitation is lines when 99 % of the force power (mean removed) sits in at most
    ``max(4, n / 500)`` bins of the whole record's DFT; the lines are then the periodogram's
    local maxima within ``floor_db`` of its strongest bin.

    Parameters
    ----------
    force_N : ndarray
        The force sequence.
    sample_period_s : float
        T in s (the bins are at ``2 pi k / (n T)`` rad/s).
    floor_db : float
        Weakest line kept, relative to the strongest (dB of power).

    Returns
    -------
    ndarray of int or None
        Bin indices ``k >= 1`` of the lines.

    """
    del sample_period_s  # the bins do not depend on it; kept for a self-describing call
    f = np.asarray(force_N, dtype=float)
    P = np.abs(np.fft.rfft(f - f.mean())) ** 2
    P[0] = 0.0
    total = P.sum()
    if not total > 0:
        return None
    count = int(np.searchsorted(np.cumsum(np.sort(P)[::-1]), 0.99 * total)) + 1
    if count > max(4, f.size // 500):
        return None
    left = np.concatenate([[0.0], P[:-1]])
    right = np.concatenate([P[1:], [0.0]])
    peak = (P >= left) & (P >= right) & (P >= P.max() * 10.0 ** (floor_db / 10.0))
    peak[0] = False
    return np.flatnonzero(peak)


def combine_responses(responses: Sequence[FrequencyResponse]) -> FrequencyResponse:
    """Pool estimates of one display from several captures on one frequency grid.

    The pooled Z is the inverse-variance weighted mean (independent runs), its standard error
    ``(sum 1/se^2)^(-1/2)``; a frequency is trusted where any run is trusted, and only the
    runs trusted there are pooled (the others where none is); where none is, the reasons are
    those of every run (bitwise or).

    Parameters
    ----------
    responses : sequence of FrequencyResponse
        Estimates on the same ``omega`` (give the same ``omega`` to
        :func:`estimate_impedance`).

    Returns
    -------
    FrequencyResponse

    """
    if not responses:
        raise EstimationError("combine_responses: no estimates to combine (no captures found)")
    if len(responses) == 1:
        return responses[0]
    omega = responses[0].omega
    for r in responses[1:]:
        if r.omega.shape != omega.shape or not np.allclose(r.omega, omega, rtol=1e-12):
            raise EstimationError(
                "combine_responses: the estimates are on different frequency grids; pass the "
                "same omega to estimate_impedance for every capture"
            )
    Z = np.array([r.Z for r in responses])
    se = np.array([r.se for r in responses])
    trusted = np.array([r.trusted for r in responses])
    use = np.where(trusted.any(axis=0), trusted, True)
    floor = 1e-12 * np.abs(Z) + np.finfo(float).tiny
    weight = use / np.maximum(se, floor) ** 2
    total = weight.sum(axis=0)
    if all(r.untrusted_why is not None for r in responses):
        codes = np.array([r.untrusted_why for r in responses])
        why = np.where(trusted.any(axis=0), 0, np.bitwise_or.reduce(codes, axis=0))
    else:
        why = None
    settings = dict(responses[0].settings)
    settings["n_captures"] = len(responses)
    settings["source"] = [r.settings.get("source") for r in responses]
    return FrequencyResponse(
        omega=omega,
        Z=(weight * Z).sum(axis=0) / total,
        se=1.0 / np.sqrt(total),
        coherence=np.mean([r.coherence for r in responses], axis=0),
        trusted=trusted.any(axis=0),
        n_averages=float(sum(r.n_averages for r in responses)),
        settings=settings,
        untrusted_why=why,
    )


# --- implementation ---------------------------------------------------------------------
def _check_choice(name: str, value: str, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ValueError(f"{name} must be one of {allowed}, got {value!r}")


def _target_grid(
    omega: np.ndarray | None, line_omega: np.ndarray | None, series: Series
) -> np.ndarray | None:
    if omega is None:
        return None
    target = np.asarray(omega, dtype=float)
    if target.ndim != 1 or np.any(np.diff(target) <= 0) or np.any(target <= 0):
        raise ValueError("omega must be a 1-D, strictly increasing array of positive rad/s")
    if line_omega is not None:
        inside = line_omega[(line_omega >= target[0]) & (line_omega <= target[-1])]
        target = np.union1d(target, inside)
    return target


def _on_lines(omega: np.ndarray, line_omega: np.ndarray) -> np.ndarray:
    idx = np.clip(np.searchsorted(line_omega, omega), 0, line_omega.size - 1)
    near = np.minimum(np.abs(line_omega[idx] - omega),
                      np.abs(line_omega[np.maximum(idx - 1, 0)] - omega))
    return near <= 1e-9 * np.maximum(omega, 1.0)


def _fast_length(n: int, up: bool) -> int:
    """The 5-smooth number (``2^a 3^b 5^c``) nearest ``n`` from above (``up``) or below."""
    best = None
    p5 = 1
    while p5 <= 2 * n:
        p35 = p5
        while p35 <= 2 * n:
            # the power of two taking p35 to n, then one step either way
            a = max(0, (n // p35).bit_length() - 1)
            for m in (p35 << a, p35 << (a + 1)):
                if (m >= n) if up else (m <= n):
                    if best is None or (m < best if up else m > best):
                        best = m
            p35 *= 3
        p5 *= 5
    return int(best)


def _segment_count(n: int, L: int) -> int:
    """Half-overlapped segments of length ``L`` in ``n`` samples (as :func:`_welch_level`)."""
    return 1 + (n - L) // max(L - L // 2, 1)


def _welch_levels(series: Series, lowest_rad_s: float | None, segment_s: float | None):
    """Segment lengths, longest first (the rule of decision 0133).

    The wanted longest length is the requested one (``segment_s``, at most the capture),
    else the one resolving ``lowest_rad_s`` to ``RELATIVE_RESOLUTION`` bins, at most the cap:
    the longest length giving ``MIN_SEGMENTS`` half-overlapped segments. It is rounded up to
    a 5-smooth length (numpy's pocketfft is 3-10x slower at a length with a large prime
    factor) where that stays within the cap; otherwise the cap itself is taken, 5-smooth or
    not (rounding it down was measured to widen the spread, decision 0133). The shorter
    levels are the wanted length halved 1, 2, 3, ... times, each rounded up to a 5-smooth
    length, down to ``MIN_SEGMENT_SAMPLES``.
    """
    n, T = series.n, series.sample_period_s
    cap = int(2 * n // (MIN_SEGMENTS + 1))
    while cap > 1 and _segment_count(n, cap) < MIN_SEGMENTS:
        cap -= 1
    wanted = cap
    if segment_s is not None:
        cap = n
        wanted = min(n, int(round(segment_s / T)))
    elif lowest_rad_s is not None and lowest_rad_s > 0:
        wanted = min(cap, math.ceil(RELATIVE_RESOLUTION * 2 * np.pi / (lowest_rad_s * T)))
    if wanted < MIN_SEGMENT_SAMPLES:
        raise EstimationError(
            f"{series.name}: {n} samples ({series.duration_s:.3g} s) is too short for the "
            f"segment-averaged estimate (needs {MIN_SEGMENT_SAMPLES} samples a segment and "
            f"{MIN_SEGMENTS} half-overlapped segments: "
            f"{MIN_SEGMENT_SAMPLES * (MIN_SEGMENTS + 1) // 2} samples): record longer"
        )
    levels = [min(_fast_length(wanted, up=True), cap)]
    half = wanted
    while (half := -(-half // 2)) >= MIN_SEGMENT_SAMPLES:
        levels.append(min(_fast_length(half, up=True), _fast_length(levels[-1] - 1, up=False)))
    return levels


def _welch_level(series: Series, L: int, motion: Motion, align: Align) -> dict[str, Any]:
    """Hann-tapered, 50 %-overlapped, mean-removed segments of length L: H1 and its error."""
    T = series.sample_period_s
    step = max(L - L // 2, 1)  # overlap L // 2 samples, as scipy.signal.welch
    n_seg = 1 + (series.n - L) // step
    window = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(L) / L)  # periodic Hann (scipy's)
    w = 2.0 * np.pi * np.fft.rfftfreq(L, d=T)
    zoh = zoh_response(w, T) if align == "zoh" else 1.0
    # Segments as strided views of the record (no index arrays), in chunks of ~2e6 samples.
    segments = {name: np.lib.stride_tricks.sliding_window_view(y, L)[::step][:n_seg]
                for name, y in (("f", series.force_N), ("x", series.position_m))}
    chunks = [slice(c[0], c[-1] + 1) for c in np.array_split(
        np.arange(n_seg), max(1, (n_seg * L) // 2_000_000 + 1)) if c.size]

    def tapered_ffts() -> list[tuple[np.ndarray, np.ndarray]]:
        return [tuple(np.fft.rfft((y - y.mean(axis=1, keepdims=True)) * window, axis=1)
                      for y in (segments["f"][rows], segments["x"][rows])) for rows in chunks]

    ffts = shared(series, ("welch_segments", L), tapered_ffts)

    def force_terms() -> tuple[np.ndarray, ...]:
        # the held force's segment spectra and powers: the same for either motion
        F_seg = np.zeros((n_seg, w.size), dtype=complex)
        P_seg = np.zeros((n_seg, w.size))
        S_ff = np.zeros(w.size)
        for rows, (F_raw, _) in zip(chunks, ffts, strict=True):
            F_seg[rows] = F_raw * zoh
            P_seg[rows] = np.abs(F_seg[rows]) ** 2
            S_ff += P_seg[rows].sum(axis=0)
        return F_seg, P_seg, S_ff / n_seg

    motions = [X if motion == "position" else 1j * w * X for _, X in ffts]

    def motion_power() -> np.ndarray:
        S_mm = np.zeros(w.size)
        for M in motions:
            S_mm += (np.abs(M) ** 2).sum(axis=0)
        return S_mm / n_seg

    F_seg, P_seg, S_ff = shared(series, ("welch_force", L, align), force_terms)
    S_mm = shared(series, ("welch_motion_power", L, motion), motion_power)
    S_mf = np.zeros(w.size, dtype=complex)
    Q_seg = np.zeros((n_seg, w.size), dtype=complex)
    for rows, M in zip(chunks, motions, strict=True):
        Q_seg[rows] = M * np.conj(F_seg[rows])
        S_mf += Q_seg[rows].sum(axis=0)
    S_mf = S_mf / n_seg
    # Equivalent independent averages of overlapped segments (Welch 1967). Plain sums, not
    # BLAS dot products: a threaded ddot costs ~10 ms per call on a busy machine.
    energy = float(np.sum(window * window))
    ks = np.arange(1, min(n_seg - 1, (L - 1) // step) + 1)
    rho = np.array([np.sum(window[: L - k * step] * window[k * step:]) / energy for k in ks])
    n_eff = n_seg / (1.0 + 2.0 * float(np.sum((1.0 - ks / n_seg) * rho**2)))

    def sweep_share() -> np.ndarray:
        # Where the force's power at w sits in few segments (a sweep), the taper's lag term is
        # the same in every run and the residual does not hold it; for a stationary force it
        # is as random as the noise and already in the residual. Participation ratio of the
        # segments' power, smoothed over 2 DERIVATIVE_BINS + 1 bins: ~1 stationary, ~2 / K
        # swept.
        P_smooth = _box(P_seg, 2 * DERIVATIVE_BINS + 1)
        with np.errstate(divide="ignore", invalid="ignore"):
            return (P_smooth.sum(axis=0) ** 2 / (n_seg * (P_smooth**2).sum(axis=0))) < SWEPT_SHARE

    swept = shared(series, ("welch_swept", L, align), sweep_share)
    with np.errstate(divide="ignore", invalid="ignore"):
        G = S_mf / S_ff
        coherence = np.clip(np.abs(S_mf) ** 2 / (S_ff * S_mm), 0.0, 1.0)
        residual = S_mm * (1.0 - coherence) * n_eff / max(n_eff - 1.0, 1.0)
        rel = np.sqrt(residual / (n_eff * S_ff)) / np.abs(G) / np.sqrt(2.0)  # per component
        # Resolution bias (module docstring): E[G_k] - G(w_k) = G''(w_k) dw^2 / 6 to leading
        # order; the second difference of neighbouring bins estimates G'' dw^2.
        curvature = np.zeros_like(G)
        curvature[1:-1] = G[2:] - 2.0 * G[1:-1] + G[:-2]
        bias = np.abs(curvature) / 6.0 / np.abs(G)
    taper = np.zeros(w.size)
    if np.any(swept):
        # The taper's first and second time derivatives (per s, per s^2): w x = h * (w f)
        # + (t h) * (w' f) + (t^2 h / 2) * (w'' f) + ..., so H1 = G + j G' c1 - G'' c2 / 2
        # with c_i = <F_(w^(i)) F_w*> / <|F_w|^2>, computable from the force alone.
        phase = 2.0 * np.pi * np.arange(L) / L
        d1 = (np.pi / (L * T)) * np.sin(phase)
        d2 = 2.0 * (np.pi / (L * T)) ** 2 * np.cos(phase)

        def derivative_ffts() -> list[tuple[np.ndarray, np.ndarray]]:
            out = []
            for rows in chunks:
                f = segments["f"][rows]
                f = f - f.mean(axis=1, keepdims=True)
                out.append((np.fft.rfft(f * d1, axis=1), np.fft.rfft(f * d2, axis=1)))
            return out

        def lag_sums() -> tuple[np.ndarray, np.ndarray]:
            S_f1 = np.zeros(w.size, dtype=complex)
            S_f2 = np.zeros(w.size, dtype=complex)
            for rows, (F1, F2) in zip(chunks, shared(series, ("welch_taper_derivatives", L),
                                                     derivative_ffts), strict=True):
                F = np.conj(F_seg[rows])
                S_f1 += (F1 * zoh * F).sum(axis=0)
                S_f2 += (F2 * zoh * F).sum(axis=0)
            return S_f1, S_f2

        S_f1, S_f2 = shared(series, ("welch_lag_sums", L, align), lag_sums)
        with np.errstate(divide="ignore", invalid="ignore"):
            taper = _lag_term(G, S_f1 / n_seg / S_ff, S_f2 / n_seg / S_ff,
                              2.0 * np.pi / (L * T), swept)
    with np.errstate(divide="ignore", invalid="ignore"):
        # Correlation of the errors of neighbouring bins, measured from the segments' error
        # terms (M - G F) F* (smoothed over 9 bins): 4/9 for white noise through the taper,
        # about 0 for the taper's own leakage (a noise-free capture), which the white-noise
        # value would overstate between bins.
        err = Q_seg - G[None, :] * P_seg
        num = _box((err[:, :-1] * np.conj(err[:, 1:])).real.sum(axis=0), 9)
        power = _box((np.abs(err) ** 2).sum(axis=0), 9)
        rho_next = np.full(w.size, HANN_BIN_CORRELATION)
        rho_next[:-1] = np.clip(np.nan_to_num(num / np.sqrt(power[:-1] * power[1:]),
                                              nan=HANN_BIN_CORRELATION), -1.0, 1.0)
    return {"omega": w, "G": G, "rel": rel, "bias": bias, "taper": taper, "swept": swept,
            "rho_next": rho_next,
            "coherence": coherence,
            "S_ff": S_ff, "n_eff": float(n_eff), "dw": 2.0 * np.pi / (L * T), "L": L}


def _box(x: np.ndarray, width: int) -> np.ndarray:
    """Sum over ``width`` (odd, < 16) neighbouring bins along the last axis, zero beyond the ends.

    Shifted slices added in the order of numpy's pairwise sum (so equal, bit for bit, to
    ``sliding_window_view(padded, width, axis=-1).sum(axis=-1)``) without its slow strided
    reduction: sequentially below 8 terms, else 8 partial sums added as a tree, then the rest.
    """
    half, n = width // 2, x.shape[-1]
    padded = np.pad(x, [(0, 0)] * (x.ndim - 1) + [(half, half)])
    terms = [padded[..., k:k + n] for k in range(width)]
    if width < 8:
        total = terms[0].copy()
        for term in terms[1:]:
            total += term
        return total
    r = terms[:8]
    total = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    for term in terms[8:]:
        total += term
    return total


def _lag_term(G: np.ndarray, c1: np.ndarray, c2: np.ndarray, dw: float,
              at: np.ndarray) -> np.ndarray:
    """|j G' c1 - G'' c2 / 2| / |G|: the taper's leading lag bias, relative (module docstring).

    G' and G'' come from a local quadratic fit over ``DERIVATIVE_BINS`` bins on each side;
    computed at the bins ``at`` (a mask), zero elsewhere.
    """
    m = DERIVATIVE_BINS
    out = np.zeros(G.size)
    if G.size < 2 * m + 1:
        return out
    k = np.arange(-m, m + 1)
    fit = np.linalg.pinv(np.vander(k, 3, increasing=True))  # rows: value, slope, curvature
    padded = np.pad(np.nan_to_num(G), m, mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * m + 1)
    coef = windows[at] @ fit.T
    d1G, d2G = coef[:, 1] / dw, 2.0 * coef[:, 2] / dw**2
    out[at] = np.nan_to_num(np.abs(1j * d1G * c1[at] - 0.5 * d2G * c2[at]) / np.abs(G[at]))
    return out


def _welch_estimate(
    series: Series,
    motion: Motion,
    align: Align,
    target: np.ndarray | None,
    band_rad_s: tuple[float, float] | None,
    line_bins: np.ndarray | None,
    segment_s: float | None,
    force_floor_db: float,
    confidence: float,
) -> dict[str, Any]:
    T = series.sample_period_s
    floor = 10.0 ** (force_floor_db / 10.0)
    lowest = band_rad_s[0] if band_rad_s is not None else None
    levels = _welch_levels(series, lowest, segment_s)
    first = _welch_level(series, levels[0], motion, align)
    # The excitation's lowest excited frequency bounds the resolution needed, too.
    excited = np.flatnonzero(first["S_ff"][1:] >= floor * first["S_ff"][1:].max()) + 1
    if segment_s is None and line_bins is None and excited.size:
        low = first["omega"][excited[0]]
        low = max(low, lowest) if lowest is not None else low
        if low > 2.0 * first["dw"]:
            shorter = _welch_levels(series, low, None)
            if shorter[0] < levels[0]:
                levels = shorter
                first = _welch_level(series, levels[0], motion, align)
    spectra = [first] + [_welch_level(series, L, motion, align) for L in levels[1:]]
    if target is None:
        w0 = first["omega"]
        target = w0[(w0 > 0) & (w0 < np.pi / T)]
        if line_bins is not None:
            target = np.union1d(target, 2.0 * np.pi * line_bins / (series.n * T))
    w = np.asarray(target, dtype=float)
    if w[-1] > np.pi / T:
        raise EstimationError(
            f"omega reaches {w[-1]:.4g} rad/s, above the capture's Nyquist frequency "
            f"{np.pi / T:.4g} rad/s; clip the grid"
        )
    # Per frequency: among the segment lengths whose bins are at most w / RELATIVE_RESOLUTION
    # apart (the longest always), a shorter one replaces a longer one only when its stated
    # variance, averaged over 9 of its bins, is below LEVEL_GAIN of it: short segments average
    # more noise away, long ones leak less (a noise-free capture's error is the leakage of the
    # record's transient and edges, not noise), and the margin keeps the choice from following
    # the scatter of the error estimate itself.
    level = np.zeros(w.size, dtype=int)
    best = np.full(w.size, np.inf)
    kernel = np.ones(9) / 9.0
    # A sweep keeps the longest segments: the shorter ones' stated error misses their larger
    # lag bias, so it cannot choose between them.
    swept_at = np.interp(w, first["omega"], first["swept"].astype(float)) > 0
    for j, spec in enumerate(spectra):
        allowed = ((spec["dw"] <= w / RELATIVE_RESOLUTION) & ~swept_at) | (j == 0)
        mse = np.nan_to_num(spec["rel"] ** 2 + spec["bias"] ** 2, nan=np.inf)
        rel2 = np.convolve(mse, kernel, mode="same")
        score = np.interp(w, spec["omega"], rel2)
        better = allowed & (score < (LEVEL_GAIN if j else 1.0) * best)
        level[better], best[better] = j, score[better]
    G = np.full(w.size, np.nan, dtype=complex)
    rel = np.full(w.size, np.nan)
    bias = np.zeros(w.size)
    taper = np.zeros(w.size)
    coherence = np.zeros(w.size)
    s_ff = np.zeros(w.size)
    n_eff = np.zeros(w.size)
    dof_gain = np.ones(w.size)
    for j, spec in enumerate(spectra):
        use = level == j
        if not np.any(use):
            continue
        interp = lambda y, spec=spec, use=use: np.interp(w[use], spec["omega"], y)  # noqa: E731
        G[use] = interp(spec["G"].real) + 1j * interp(spec["G"].imag)
        # Between bins the estimate averages two neighbours whose errors correlate by the
        # measured rho, so its error is smaller; its stated error averages the neighbours'
        # residuals, whose correlation is about rho^2, so it has more degrees of freedom
        # (Satterthwaite): 1 / (a^2 + b^2 + 2 a b rho^2) times a bin's, a = 1 - frac, b = frac.
        frac = np.mod(w[use] / spec["dw"], 1.0)
        rho = spec["rho_next"][np.clip(np.floor(w[use] / spec["dw"]).astype(int), 0,
                                       spec["rho_next"].size - 1)]
        shrink = (1 - frac) ** 2 + frac**2 + 2 * frac * (1 - frac) * rho
        rel[use] = interp(spec["rel"]) * np.sqrt(shrink)
        dof_gain[use] = 1.0 / ((1 - frac) ** 2 + frac**2 + 2 * frac * (1 - frac) * rho**2)
        bias[use] = interp(np.nan_to_num(spec["bias"]))
        taper[use] = interp(spec["taper"])
        coherence[use] = interp(np.nan_to_num(spec["coherence"]))
        s_ff[use] = interp(spec["S_ff"]) / spec["S_ff"][1:].max()
        n_eff[use] = spec["n_eff"]
    dof = 2.0 * np.maximum(n_eff - 1.0, 1.0) * dof_gain
    if line_bins is not None:
        on = _on_lines(w, 2.0 * np.pi * line_bins / (series.n * T))
        lines = _line_estimate(series, motion, align, line_bins)
        k = np.rint(w[on] * series.n * T / (2.0 * np.pi)).astype(int)
        pick = np.searchsorted(lines["bins"], k)
        G[on], rel[on], coherence[on] = lines["G"][pick], lines["rel"][pick], lines["coh"][pick]
        dof[on] = 2.0 * lines["n_noise"][pick]
        n_eff[on] = lines["n_noise"][pick]
        bias[on] = 0.0
    # A sweep: the whole record's local polynomial estimate where swept (decision 0134).
    excited = s_ff >= floor
    sweep = None
    if (line_bins is None and segment_s is None and np.any(excited)
            and swept_at[excited].mean() >= SWEEP_RECORD_SHARE):
        w_bins, F_rec, M_rec = _record_spectra(series, motion, align)
        sweep = check_local_polynomial(
            local_polynomial(F_rec, M_rec, w_bins[1], w, swept_at & excited), F_rec, M_rec,
            w_bins[1], w, {"G": G, "rel": rel, "lag": TAPER_BOUND * taper, "resolution": bias})
        on_sweep = sweep["valid"]
        G[on_sweep], rel[on_sweep] = sweep["G"][on_sweep], sweep["rel"][on_sweep]
        coherence[on_sweep] = sweep["coherence"][on_sweep]
        dof[on_sweep] = sweep["dof"][on_sweep]
        n_eff[on_sweep] = sweep["dof"][on_sweep] / 2.0
    # Student's t and normal quantiles, the functions scipy.stats calls; scipy.special costs
    # ~0.3 s to import, so only an estimate imports it (decision 0141).
    from scipy import special

    q = 0.5 + confidence / 2.0
    level_of_t = special.stdtrit(dof, q) / special.ndtri(q)
    # The taper's lag bias (module docstring), where it exceeds the noise: added to the band.
    taper = np.where(taper > rel * level_of_t, TAPER_BOUND * taper, 0.0)
    if line_bins is not None:
        taper[on] = 0.0
    if sweep is not None:  # no taper; the local model's significant approximation error
        taper[on_sweep] = sweep["approx"][on_sweep]
    with np.errstate(divide="ignore", invalid="ignore"):
        Z = 1.0 / (1j * w * G) if motion == "position" else 1.0 / G
        se = np.abs(Z) * rel * level_of_t + np.abs(Z) * taper / special.ndtri(q)
    return {
        "omega": w, "Z": Z, "se": se, "coherence": coherence,
        "excited": excited,
        "resolved": w >= 2.0 * first["dw"],
        "sweep": None if sweep is None else "local_polynomial",
        "n_averages": float(np.median(n_eff)), "segments_s": [L * T for L in levels],
    }


def _record_spectra(
    series: Series, motion: Motion, align: Align
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The whole record's one-sided DFT bins (rad/s), force (hold-aligned) and motion."""
    T = series.sample_period_s
    w = 2.0 * np.pi * np.fft.rfftfreq(series.n, d=T)
    F, X = shared(series, ("whole_record_rfft",), lambda: (
        np.fft.rfft(series.force_N - series.force_N.mean()),
        np.fft.rfft(series.position_m - series.position_m.mean())))
    if align == "zoh":
        F = F * zoh_response(w, T)
    return w, F, (X if motion == "position" else 1j * w * X)


def _line_estimate(
    series: Series, motion: Motion, align: Align, bins: np.ndarray
) -> dict[str, np.ndarray]:
    """Whole-record DFT at the lines; noise from the neighbouring unexcited bins."""
    w, F, M = _record_spectra(series, motion, align)
    busy = np.zeros(w.size, bool)
    for d in (-1, 0, 1):
        busy[np.clip(bins + d, 0, w.size - 1)] = True
    busy[0] = True
    G = M[bins] / F[bins]
    rel = np.zeros(bins.size)
    coh = np.zeros(bins.size)
    n_noise = np.zeros(bins.size)
    for i, k in enumerate(bins):
        near = np.arange(max(1, k - LINE_NOISE_BINS - 1), min(w.size, k + LINE_NOISE_BINS + 2))
        near = near[~busy[near]]
        if near.size == 0:
            rel[i], coh[i], n_noise[i] = np.nan, 0.0, 1.0
            continue
        noise = float(np.mean(np.abs(M[near] - G[i] * F[near]) ** 2))
        rel[i] = np.sqrt(noise / 2.0) / np.abs(M[bins[i]])
        coh[i] = max(0.0, 1.0 - noise / max(np.abs(M[bins[i]]) ** 2, np.finfo(float).tiny))
        n_noise[i] = near.size
    return {"bins": bins, "G": G, "rel": rel, "coh": coh, "n_noise": n_noise}


def _smoothed_spectra(
    series: Series, L: int, method: Method, motion: Motion, align: Align
) -> dict[str, Any]:
    n, T = series.n, series.sample_period_s
    w = 2.0 * np.pi * np.fft.fftfreq(n, d=T)  # two-sided, negative half for conj symmetry
    F, X = shared(series, ("whole_record",), lambda: (
        np.fft.fft(series.force_N), np.fft.fft(series.position_m - series.position_m.mean())))
    if align == "zoh":
        F = shared(series, ("whole_record_zoh",), lambda: F * zoh_response(w, T))
    M = X if motion == "position" else 1j * w * X
    mask = np.ones(n)
    mask[0] = 0.0  # DC: offset and drift, not dynamics
    if not np.any(np.abs(M[1:]) > 0):
        raise EstimationError(f"{series.name}: position_m never moves; nothing to estimate")
    K1, K2, norm, s2w = _smoothers(n, L)
    # What is smoothed is the same for every window length: its DFT is computed once
    power_f = shared(series, ("dft_power_f", align), lambda: np.fft.fft(mask * np.abs(F) ** 2))
    power_m = shared(series, ("dft_power_m", motion), lambda: np.fft.fft(mask * np.abs(M) ** 2))
    cross = shared(series, ("dft_cross", motion, align), lambda: np.fft.fft(mask * M * np.conj(F)))
    S_ff = shared(series, ("S_ff", L, align), lambda: np.fft.ifft(power_f * K1).real / norm)
    S_mm = shared(series, ("S_mm", L, motion), lambda: np.fft.ifft(power_m * K1).real / norm)
    S_mf = np.fft.ifft(cross * K1) / norm
    with np.errstate(divide="ignore", invalid="ignore"):
        coherence = np.clip(np.abs(S_mf) ** 2 / (S_ff * S_mm), 0.0, 1.0)
        if method == "h1":
            G = S_mf / S_ff
            F_sq = shared(series, ("S_ff_sq", L, align),
                          lambda: np.fft.ifft(power_f * K2).real)
            var_G = S_mm * (1.0 - coherence) / (1.0 - s2w) * F_sq
            var_G = var_G / (norm**2 * S_ff**2)
            H = 1.0 / G  # F / M
            rel = np.sqrt(var_G) / np.abs(G)
        else:
            R = np.where(mask > 0, F / M, 0.0)
            if not np.all(np.isfinite(R)):
                raise EstimationError(
                    f"{series.name}: the motion spectrum is exactly zero at some bin, so the "
                    "raw ratio is infinite there; use method='h1'"
                )
            H = np.fft.ifft(np.fft.fft(R) * K1) / norm
            scatter = (np.fft.ifft(np.fft.fft(mask * np.abs(R) ** 2) * K1).real / norm
                       - np.abs(H) ** 2) / (1.0 - s2w)
            rel = np.sqrt(np.maximum(scatter, 0.0) * s2w) / np.abs(H)
        Z = H / (1j * w) if motion == "position" else H
    keep = slice(1, (n + 1) // 2)  # positive frequencies below Nyquist
    with np.errstate(invalid="ignore"):
        se = (np.abs(Z) * rel)[keep] / np.sqrt(2.0)
    return {
        "omega": w[keep],
        "Z": Z[keep],
        "se": se,
        "coherence": np.nan_to_num(coherence[keep]),
        "S_ff": S_ff[keep],
        "n_averages": float(1.0 / np.median(s2w[keep])),
    }


@functools.lru_cache(maxsize=4)
def _smoothers(n: int, L: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Circular smoothing over the n DFT bins by a centred Hamming window of L bins.

    Returns the DFTs of the window and of its square (``ifft(fft(x) * K1)`` smooths ``x``),
    the smoothed mask (the weights' sum per bin, DC left out) and the sum of the squared
    normalized weights per bin. They are the same for every capture of ``n`` samples, so the
    last four ``(n, L)`` are kept, read-only (about 6 MB each at 120 000 samples).
    """
    window = np.hamming(L)
    half = L // 2
    kernel = np.zeros(n)
    kernel[: half + 1] = window[half:]
    kernel[n - half :] = window[:half]
    K1, K2 = np.fft.fft(kernel), np.fft.fft(kernel**2)
    mask = np.ones(n)
    mask[0] = 0.0
    norm = np.fft.ifft(np.fft.fft(mask) * K1).real
    s2w = np.fft.ifft(np.fft.fft(mask) * K2).real / norm**2
    out = (K1, K2, norm, s2w)
    for a in out:
        a.flags.writeable = False
    return out


def _on_grid(spectra: dict[str, Any], omega: np.ndarray | None) -> tuple[np.ndarray, dict]:
    w = spectra["omega"]
    S_ff = spectra["S_ff"]
    values = {k: spectra[k] for k in ("Z", "se", "coherence", "S_ff")}
    values["S_ff_peak"] = float(np.max(S_ff))
    if omega is None:
        return w, values
    target = np.asarray(omega, dtype=float)
    if target.ndim != 1 or np.any(np.diff(target) <= 0) or np.any(target <= 0):
        raise ValueError("omega must be a 1-D, strictly increasing array of positive rad/s")
    if target[0] < w[0] or target[-1] > w[-1]:
        raise EstimationError(
            f"omega spans [{target[0]:.4g}, {target[-1]:.4g}] rad/s but the capture resolves "
            f"[{w[0]:.4g}, {w[-1]:.4g}] rad/s (bin spacing to Nyquist); clip the grid"
        )
    # Interpolate F/(j w Z) = the smooth dynamic stiffness, not Z with its 1/w spring term.
    stiffness = spectra["Z"] * 1j * w
    interp = lambda y: np.interp(target, w, y)  # noqa: E731
    values["Z"] = (interp(stiffness.real) + 1j * interp(stiffness.imag)) / (1j * target)
    rel = spectra["se"] / np.abs(spectra["Z"])
    values["se"] = interp(rel) * np.abs(values["Z"])
    values["coherence"] = interp(spectra["coherence"])
    values["S_ff"] = interp(S_ff)
    return target, values


def _data_phase(response: FrequencyResponse) -> np.ndarray:
    """Phase of an estimate, unwrapped along the trusted frequencies only.

    Noise at untrusted frequencies (below the excitation, near Nyquist) must not flip the
    branch of the trusted ones, so the trusted phases are unwrapped among themselves and every
    other frequency takes the branch nearest its nearest trusted neighbour.
    """
    wrapped = np.angle(response.Z)
    idx = np.flatnonzero(response.trusted)
    if idx.size == 0:
        return np.unwrap(wrapped)
    trusted_phase = np.unwrap(wrapped[idx])
    trusted_phase -= 2.0 * np.pi * np.round(trusted_phase[0] / (2.0 * np.pi))
    reference = trusted_phase[np.clip(np.searchsorted(idx, np.arange(wrapped.size)), 0,
                                      idx.size - 1)]
    phase = wrapped + 2.0 * np.pi * np.round((reference - wrapped) / (2.0 * np.pi))
    phase[idx] = trusted_phase
    return phase
