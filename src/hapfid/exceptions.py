"""Every error and warning hapfid raises, under one base each.

Catch :class:`HapfidError` for any refusal by hapfid and :class:`HapfidWarning` for any
warning. Errors are grouped by what failed, so that a caller can tell a bad input file from an
analysis that cannot be done on good data:

* input errors -- :class:`SceneError` (a scene or its effects), :class:`CaptureError` (a
  capture file: columns, metadata, timing), :class:`TrialDataError` (a perception trial file),
  :class:`LayerError` (a figure-layer table);
* analysis errors -- :class:`EstimationError`, :class:`IdentificationError`,
  :class:`CharacterizationError`, :class:`StatisticsError` (the data are readable but the
  analysis cannot be done, or did not converge), :class:`BudgetError` (the work would exceed
  its time or memory budget);
* device errors -- :class:`LinkError` and its :class:`DeviceSilentError`,
  :class:`DeviceGoneError`;
* tool errors -- :class:`CompiledPathError` (the compiled simulation path cannot run),
  :class:`FirmwareBuildError` (the firmware's host build cannot be made).

Every error also derives from the built-in class a caller would expect (``ValueError`` for
bad values, ``RuntimeError``/``TimeoutError``/``ConnectionError`` for a device).
"""

from __future__ import annotations

__all__ = [
    "BudgetError",
    "CaptureError",
    "CharacterizationError",
    "CompiledPathError",
    "CharacterizationWarning",
    "ConfigError",
    "DeviceGoneError",
    "DeviceSilentError",
    "EffectError",
    "EstimationError",
    "FirmwareBuildError",
    "HapfidError",
    "HapfidWarning",
    "IdentificationError",
    "JournalWarning",
    "LayerError",
    "LinkError",
    "PoleWarning",
    "ReleaseError",
    "SceneError",
    "SolverFallbackWarning",
    "StabilityWarning",
    "StatisticsError",
    "TrialDataError",
]


class HapfidError(Exception):
    """Base of every error hapfid raises."""


class HapfidWarning(UserWarning):
    """Base of every warning hapfid issues."""


# --- input errors ---------------------------------------------------------------------------
class SceneError(HapfidError, ValueError):
    """A scene file or mapping is invalid; the message names the field and the fix."""


class EffectError(SceneError):
    """An effect's parameters are invalid, or the effect does not fit the scene."""


class CaptureError(HapfidError, ValueError):
    """A capture file (columns, dtypes, metadata, timing) is invalid or unreadable."""


class TrialDataError(HapfidError, ValueError):
    """A perception trial file is invalid; the message names the file, row and field."""


class ConfigError(HapfidError, ValueError):
    """The workflow configuration (config/config.yaml or --config) is invalid."""


class ReleaseError(HapfidError, ValueError):
    """A release cannot be sealed as asked: tampered files, or a sealed release that differs."""


class LayerError(HapfidError, ValueError):
    """A figure-layer table does not follow its column contract."""


# --- analysis errors ------------------------------------------------------------------------
class EstimationError(HapfidError, ValueError):
    """An impedance cannot be estimated from the given data or settings."""


class IdentificationError(HapfidError, ValueError):
    """The time-domain identification cannot determine a parameter from the data."""


class CharacterizationError(HapfidError, ValueError):
    """Invalid input to the characterization, or no solver reached an optimal solution."""


class StatisticsError(HapfidError, ValueError):
    """A perception statistic cannot be computed from the given trials."""


class BudgetError(HapfidError, ValueError):
    """The estimated time or memory of a command exceeds its budget (:mod:`hapfid.budget`)."""


# --- device errors --------------------------------------------------------------------------
class LinkError(HapfidError, RuntimeError):
    """The device link failed; the message says how and what was kept.

    Raised by :func:`hapfid.capture.link.record_run`, it carries ``recording`` (the kept
    ``.partial`` run).
    """

    recording: object | None = None


class DeviceSilentError(LinkError, TimeoutError):
    """The port is open but the device sends nothing."""


class DeviceGoneError(LinkError, ConnectionError):
    """The device vanished (unplugged, or the port closed) during a capture."""


# --- tool errors ----------------------------------------------------------------------------
class CompiledPathError(HapfidError, RuntimeError):
    """The compiled simulation path was asked for but cannot run; the message names the fix.

    Raised when numba is not installed or an effect of the scene has no kernel.
    """


class FirmwareBuildError(HapfidError, RuntimeError):
    """The firmware's host build cannot be made: no source tree, no compiler, or it failed."""


# --- warnings -------------------------------------------------------------------------------
class StabilityWarning(HapfidWarning):
    """A scene lies beyond a stability boundary; the message names it and both sides."""


class PoleWarning(HapfidWarning, RuntimeWarning):
    """An impedance was evaluated at a pole (the value there is ``inf``)."""


class JournalWarning(HapfidWarning):
    """A capture journal was recovered: what was torn or replayed, and what was kept."""


class CharacterizationWarning(HapfidWarning):
    """An MBK fit is optimal but misleading.

    The impedance is active (``Re Z < 0``) in the band, or a parameter sits at its bound
    ``>= 0`` (the best mass-damper-spring would need it negative).
    """


class SolverFallbackWarning(HapfidWarning):
    """The first solver failed and the fit was obtained from a fallback solver."""
