"""Characterizing an impedance as a mass, damper, spring (paper section 5, eq. 8-11).

* :mod:`~hapfid.characterize.quadrature` -- frequency grids, weighting functions ``W(w)`` and
  the quadrature of eq. 8;
* :mod:`~hapfid.characterize.distortion` -- the Average Distortion Error (eq. 8);
* :mod:`~hapfid.characterize.mbk` -- the optimal mass-damper-spring model (eq. 9-11), a
  second-order cone program solved with cvxpy, and :func:`characterize_scene` for a scene's
  theoretical impedance;
* :mod:`~hapfid.characterize.fast` -- the same fit by a certified Newton solver, vectorized over
  scenes (:func:`solve_batch`, :func:`fit_mbk_batch`; the default of :func:`fit_mbk`);
* :mod:`~hapfid.characterize.ranges` -- how well the data determine a fit: each parameter's
  range within the fit's tolerance (:func:`parameter_ranges`, ``fit_mbk(..., ranges=True)``).
"""

from .._lazy import attach

_EXPORTS = {
    "CharacterizationError": "..exceptions",
    "SolverFallbackWarning": "..exceptions",
    "Rule": ".quadrature",
    "Spacing": ".quadrature",
    "Weight": ".quadrature",
    "characterization_grid": ".quadrature",
    "quadrature_weights": ".quadrature",
    "weight_values": ".quadrature",
    "ade": ".distortion",
    "DEFAULT_SOLVERS": ".mbk",
    "DEFAULT_TOL": ".mbk",
    "MBKFit": ".mbk",
    "MBKProblem": ".mbk",
    "characterize_scene": ".mbk",
    "fit_mbk": ".mbk",
    "fit_warnings": ".mbk",
    "CharacterizationWarning": "..exceptions",
    "mbk_impedance": ".mbk",
    "BatchFit": ".fast",
    "fit_mbk_batch": ".fast",
    "solve_batch": ".fast",
    "parameter_ranges": ".ranges",
}
__getattr__, __dir__, __all__ = attach(__name__, _EXPORTS)
