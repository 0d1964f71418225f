"""Time-domain identification of mass, damping and stiffness (paper section 6.2, eq. 20-21).

The display is modelled as ``f(t) = m x'' + b x' + k x`` with ``f`` the exogenous force. From a
capture, :func:`identify_mbk`

1. aligns the held force with the sampled motion: ``F_k`` is applied over ``[t_k, t_{k+1})``,
   so the force *at* ``t_k`` is ``(F_{k-1} + F_k) / 2``, the same half-sample correction
   (``e^{-j w T/2}``, here with ``cos(w T/2)`` for the hold's ``sinc(w T/2)``, which differ
   by < 0.2 % below 25 Hz at 1 kHz) that :func:`hapfid.estimate_impedance` applies in the
   frequency domain (``align="zoh"``). Without it (``align="samples"``) the force leads the
   motion by half a sample and ``b`` is biased by about ``(k - m w^2) T / 2`` at the
   frequencies that dominate the fit (``+k T / 2`` for a spring driven slowly);
2. low-passes force and position with the same zero-phase Butterworth filter (``filtfilt``):
   a linear filter applied to both sides keeps ``f = m x'' + b x' + k x`` exact, so the
   cut-off only decides which band dominates the fit and how much noise enters;
3. differentiates the filtered position numerically (central differences:
   ``(x_{k+1} - x_{k-1}) / 2T`` and ``(x_{k+1} - 2 x_k + x_{k-1}) / T^2``, zero phase, gain
   error ``(w T)^2 / 6`` and ``/ 12``: < 0.4 % at 25 Hz, 1 kHz), and drops the filter's edge
   transients (``trim_s`` at each end);
4. solves eq. 21 by least squares on unit-norm columns through the SVD (the pseudo-inverse,
   stable however different the columns' scales), and refuses when the scaled design is
   ill-conditioned, naming the parameters the excitation cannot separate (a single sine
   makes acceleration proportional to position; no motion identifies nothing);
5. reports standard errors from a heteroscedasticity- and autocorrelation-consistent
   (Newey-West, Bartlett) covariance: the residuals of filtered signals are correlated over
   about ``1 / cutoff`` and plain least-squares errors would be too small.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import numpy as np

from ._series import as_series
from .exceptions import IdentificationError

__all__ = ["IdentificationError", "MBKEstimate", "PARAMETERS", "identify_mbk"]

#: Parameter names in column order of the regression.
PARAMETERS = ("mass_kg", "damping_Ns_per_m", "stiffness_N_per_m")
_SYMBOL = {"mass_kg": "m", "damping_Ns_per_m": "b", "stiffness_N_per_m": "k"}


@dataclass(frozen=True, repr=False)
class MBKEstimate:
    """Identified mass, damping and stiffness of a display.

    Attributes
    ----------
    params : dict[str, float]
        ``mass_kg``, ``damping_Ns_per_m``, ``stiffness_N_per_m``.
    se : dict[str, float]
        Their standard errors (Newey-West).
    condition_number : float
        Condition number of the column-scaled regression matrix.
    r_squared : float
        Fraction of the (filtered) force power the model explains.
    n_samples : int
        Rows of the regression.
    settings : dict
        Filter, alignment and thresholds used, and the capture's name (for provenance).

    """

    params: dict[str, float]
    se: dict[str, float]
    condition_number: float
    r_squared: float
    n_samples: int
    settings: dict[str, Any] = field(default_factory=dict)

    @property
    def m(self) -> float:
        """Mass in kg."""
        return self.params["mass_kg"]

    @property
    def b(self) -> float:
        """Damping in N s/m."""
        return self.params["damping_Ns_per_m"]

    @property
    def k(self) -> float:
        """Stiffness in N/m."""
        return self.params["stiffness_N_per_m"]

    def as_record(self) -> dict[str, Any]:
        """Flat mapping (parameters, ``*_se``, condition number, R^2) for a table row."""
        row: dict[str, Any] = dict(self.params)
        row.update({f"{k}_se": v for k, v in self.se.items()})
        row.update(
            condition_number=self.condition_number, r_squared=self.r_squared,
            n_samples=self.n_samples,
        )
        return row

    #: Unit of each column of :meth:`to_frame` (``""``: dimensionless; None: text).
    FRAME_UNITS: ClassVar[dict[str, str | None]] = {
        "mass_kg": "kg", "damping_Ns_per_m": "N s/m", "stiffness_N_per_m": "N/m",
        "mass_kg_se": "kg", "damping_Ns_per_m_se": "N s/m", "stiffness_N_per_m_se": "N/m",
        "condition_number": "", "r_squared": "", "n_samples": "", "settings": None,
    }

    def to_frame(self) -> Any:
        """The estimate as a one-row table (:meth:`as_record` and the settings as JSON).

        Returns
        -------
        pandas.DataFrame
            Units in the names and in ``frame.attrs["units"]``; :meth:`from_frame` of it (or
            of its parquet file) gives the estimate back exactly.

        """
        from ._frames import dumps
        from ._frames import frame as table

        row = {k: [v] for k, v in self.as_record().items()}
        row["settings"] = [dumps(self.settings)]
        return table(row, self.FRAME_UNITS)

    @classmethod
    def from_frame(cls, frame: Any) -> list[MBKEstimate]:
        """The estimates of a :meth:`to_frame` table (one per row).

        Parameters
        ----------
        frame : pandas.DataFrame
            Rows written by :meth:`to_frame`.

        Returns
        -------
        list of MBKEstimate

        """
        import json

        names = ("mass_kg", "damping_Ns_per_m", "stiffness_N_per_m")
        return [
            cls(params={n: float(r[n]) for n in names},
                se={n: float(r[f"{n}_se"]) for n in names},
                condition_number=float(r["condition_number"]),
                r_squared=float(r["r_squared"]), n_samples=int(r["n_samples"]),
                settings=json.loads(r["settings"]))
            for _, r in frame.iterrows()
        ]

    def _summary(self) -> list[tuple[str, str]]:
        from ._frames import quantity

        def est(name: str, unit: str) -> str:
            return f"{quantity(self.params[name])} +- {quantity(self.se[name], unit, 2)}"

        return [
            ("m", est("mass_kg", "kg")), ("b", est("damping_Ns_per_m", "N s/m")),
            ("k", est("stiffness_N_per_m", "N/m")),
            ("fit", f"R^2 {quantity(self.r_squared, '', 4)}, condition "
                    f"{quantity(self.condition_number, '', 3)}, {self.n_samples} samples"),
        ]

    def __repr__(self) -> str:
        return "MBKEstimate(" + "; ".join(f"{k} = {v}" if len(k) == 1 else f"{k} {v}"
                                          for k, v in self._summary()) + ")"

    def _repr_html_(self) -> str:
        from ._frames import summary_html

        return summary_html("MBKEstimate (identified m, b, k)", self._summary())


def identify_mbk(
    capture: Any,
    *,
    cutoff_hz: float = 20.0,
    filter_order: int = 4,
    trim_s: float | None = None,
    align: Literal["zoh", "samples"] = "zoh",
    max_condition: float = 1e6,
    min_r_squared: float = 0.5,
    hac_lags: int | None = None,
    force_column: str = "force_exogenous_N",
) -> MBKEstimate:
    """Identify ``m, b, k`` of ``f = m x'' + b x' + k x`` from one capture (eq. 20-21).

    Parameters
    ----------
    capture : Capture or DataFrame
        A gap-free capture (:func:`hapfid.capture.logs.read_capture`, :func:`hapfid.simulate`).
    cutoff_hz : float
        Cut-off of the zero-phase low-pass on force and position. Position noise reaches the
        acceleration column amplified by ``w^4``, so its power grows like ``cutoff^5`` and,
        as noise on a regressor, biases m low. Measured on the simulated Phantom
        (``config/scenes/phantom_open_loop.yaml``, 2 um noise, 5 runs): bias of m in units of
        its standard error 1.2 at 20 Hz, 2.1 at 25 Hz, 3.9 at 30 Hz; hence the default 20 Hz
        (the chirp's 20-25 Hz top still enters, attenuated on both sides alike).
    filter_order : int
        Order of the Butterworth filter (applied forward and backward: twice this in effect).
    trim_s : float, optional
        Seconds dropped at each end (filter edge transients); default ``5 / cutoff_hz``.
    align : {"zoh", "samples"}
        Half-sample alignment of the held force (default) or none.
    max_condition : float
        Refuse when the column-scaled regression's condition number exceeds this.
    min_r_squared : float
        Refuse when the model explains less of the force power (too noisy, or not an MBK).
    hac_lags : int, optional
        Newey-West lags; default ``ceil(4 / (cutoff_hz T))``, the filtered residuals'
        correlation length.
    force_column : str
        The force column (default the exogenous force).

    Returns
    -------
    MBKEstimate

    Raises
    ------
    IdentificationError
        Too short for the filter, no motion, a parameter the excitation cannot identify, or a
        fit that explains too little; also gaps and bad columns (:class:`hapfid.CaptureError`).

    """
    if align not in ("zoh", "samples"):
        raise ValueError(f"align must be 'zoh' or 'samples', got {align!r}")
    series = as_series(capture, force_column=force_column)
    T = series.sample_period_s
    nyquist_hz = 0.5 / T
    if not 0 < cutoff_hz < nyquist_hz:
        raise ValueError(f"cutoff_hz = {cutoff_hz}: give a cut-off in (0, {nyquist_hz:g}) Hz")
    trim_s = 5.0 / cutoff_hz if trim_s is None else float(trim_s)
    trim = max(2, math.ceil(trim_s / T))
    if series.n < 20 * trim:
        raise IdentificationError(
            f"{series.name}: {series.duration_s:.3g} s is too short to identify m, b, k with a "
            f"{cutoff_hz:g} Hz zero-phase filter (edge trim {trim * T:.3g} s at each end; "
            f"needs >= {20 * trim * T:.3g} s): record longer or raise cutoff_hz"
        )
    force = series.force_N
    if align == "zoh":
        force = np.concatenate([force[:1], 0.5 * (force[1:] + force[:-1])])
    from scipy import signal  # 0.55 s to import: only when fitting (decision 0141)

    sos = signal.butter(filter_order, cutoff_hz, fs=1.0 / T, output="sos")
    f = signal.sosfiltfilt(sos, force)
    x = signal.sosfiltfilt(sos, series.position_m)
    v = (x[2:] - x[:-2]) / (2.0 * T)
    a = (x[2:] - 2.0 * x[1:-1] + x[:-2]) / T**2
    rows = slice(trim, x.size - 2 - trim)
    A = np.column_stack([a[rows], v[rows], x[1:-1][rows]])
    y = f[1:-1][rows]
    scale = np.linalg.norm(A, axis=0)
    if not np.all(scale > 0) or np.ptp(series.position_m) == 0:
        raise IdentificationError(
            f"{series.name}: position_m does not move, so m, b, k cannot be identified; check "
            "the excitation (excitation.amplitude_N) and the position sensor"
        )
    U, S, Vt = np.linalg.svd(A / scale, full_matrices=False)
    condition = float(S[0] / S[-1])
    if not condition <= max_condition:
        involved = [_SYMBOL[p] for p, c in zip(PARAMETERS, Vt[-1], strict=True) if abs(c) > 0.3]
        raise IdentificationError(
            f"{series.name}: the excitation cannot identify {' and '.join(involved)} separately "
            f"(condition number {condition:.3g} > {max_condition:g}: their columns are nearly "
            "proportional, e.g. a single sine makes x'' = -w^2 x); excite a band of "
            "frequencies (chirp 0.1-25 Hz or white noise)"
        )
    theta_scaled = Vt.T @ ((U.T @ y) / S)
    theta = theta_scaled / scale
    resid = y - A @ theta
    r_squared = float(1.0 - resid @ resid / (y @ y))
    if not r_squared >= min_r_squared:
        raise IdentificationError(
            f"{series.name}: m, b, k explain only {100 * max(r_squared, 0):.1f} % of the force "
            f"power (needs {100 * min_r_squared:.0f} %): the capture is too noisy or the display "
            "is far from a mass-damper-spring; record a longer or stronger excitation, or "
            "lower cutoff_hz"
        )
    lags = math.ceil(4.0 / (cutoff_hz * T)) if hac_lags is None else int(hac_lags)
    cov_scaled = _newey_west(A / scale, resid, S, Vt, lags)
    se = np.sqrt(np.diag(cov_scaled)) / scale
    settings = {
        "cutoff_hz": cutoff_hz, "filter_order": filter_order, "trim_s": trim * T,
        "align": align, "max_condition": max_condition, "min_r_squared": min_r_squared,
        "hac_lags": lags, "sample_period_s": T, "duration_s": series.duration_s,
        "source": series.name,
    }
    return MBKEstimate(
        params=dict(zip(PARAMETERS, map(float, theta), strict=True)),
        se=dict(zip(PARAMETERS, map(float, se), strict=True)),
        condition_number=condition,
        r_squared=r_squared,
        n_samples=int(y.size),
        settings=settings,
    )


def _newey_west(A, resid, S, Vt, lags: int) -> np.ndarray:
    """HAC covariance ``(A'A)^-1 Omega (A'A)^-1`` with Bartlett weights over ``lags``."""
    g = A * resid[:, None]
    omega = g.T @ g
    for lag in range(1, min(lags, g.shape[0] - 1) + 1):
        gamma = g[lag:].T @ g[:-lag]
        omega += (1.0 - lag / (lags + 1.0)) * (gamma + gamma.T)
    inv = (Vt.T / S**2) @ Vt  # (A'A)^-1 from the SVD
    return inv @ omega @ inv
