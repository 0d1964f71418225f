"""hapfid where its users work: python-control, pandas (parquet round trips), notebooks."""

from __future__ import annotations

import importlib
import math
import pkgutil
import warnings

import numpy as np
import pandas as pd
import pytest
from conftest import ROOT, make_scene

import hapfid
from hapfid.theory import (
    closed_loop_poles,
    discrete_loop,
    impedance_frd,
    largest_delay_s,
    max_pole_modulus,
)
from hapfid.theory.hybrid import hybrid_impedance

try:
    import control
except ImportError:  # the control extra is not installed: its tests skip, the rest run
    control = None
needs_control = pytest.mark.skipif(control is None, reason="python-control (the control extra)")

#: The same models on both sides: stable and unstable, with and without delay and filter.
SCENES = {
    "spring_damper": dict(),
    "delay_5ms": dict(delay_s=0.005),
    "damper": dict(env="damper", K=0.0),
    "bare_spring": dict(env="spring", B=0.0, cutoff_rad_s=None),
    "stiff_light": dict(K=400.0, B=2.0, m=0.05, cutoff_rad_s=300.0, delay_s=0.002),
    "unstable_20ms": dict(delay_s=0.02),
}


def nyquist_grid(scene: hapfid.Scene, low: float = 0.1, n: int = 600) -> np.ndarray:
    top = math.pi / scene.sample_period_s
    return np.geomspace(low, top * (1 - 1e-6), n)


# --- python-control ----------------------------------------------------------------------------
@needs_control
@pytest.mark.parametrize("name", SCENES)
def test_discrete_loop_poles_are_hapfids_closed_loop_poles(name):
    scene = make_scene(**SCENES[name])
    ours = closed_loop_poles(scene)
    theirs = np.asarray(control.poles(discrete_loop(scene).admittance))
    theirs = theirs[np.abs(theirs) > 1e-12]  # z = 0: delay states, no dynamics
    if scene.K == 0:  # the damper's position drift z = 1, which hapfid divides out
        drift = np.argmin(np.abs(theirs - 1.0))
        assert abs(theirs[drift] - 1.0) < 1e-9
        theirs = np.delete(theirs, drift)
    assert theirs.size == ours.size
    for pole in ours:
        assert np.min(np.abs(theirs - pole)) < 1e-9 * max(1.0, abs(pole))


def conditioning_tolerance(scene: hapfid.Scene, w: np.ndarray) -> np.ndarray:
    """1e-10 relative, plus what expanded coefficients of G(z) lose near its pole z = 1.

    A polynomial with a double root at z = 1 evaluated from its coefficients has a relative
    error of about eps / |z - 1|^2 there (hapfid's closed form keeps 1/G_zoh factored).
    """
    z = np.exp(1j * w * scene.sample_period_s)
    return 1e-10 + 10 * np.finfo(float).eps / np.abs(z - 1.0) ** 2


@needs_control
@pytest.mark.parametrize("name", SCENES)
@pytest.mark.parametrize("human_force", ["held", "continuous", "continuous_fundamental"])
def test_impedance_from_the_transfer_functions_is_hybrid_impedance(name, human_force):
    # Up to 0.99 of Nyquist: at z = -1 the ZOH device's sampling zero is near (ill-posed).
    scene = make_scene(**SCENES[name])
    low = 30.0 if human_force == "continuous_fundamental" else 0.1  # 1 - (~1): cancellation
    w = np.geomspace(low, 0.99 * math.pi / scene.sample_period_s, 600)
    ours = hybrid_impedance(scene, w, human_force)
    theirs = discrete_loop(scene).impedance(w, human_force)
    error = np.abs(theirs / ours - 1.0)
    assert np.all(error <= conditioning_tolerance(scene, w)), float(error.max())
    above = w >= 30.0
    assert error[above].max() <= 1e-10


def delay_margin_samples(loop, T: float) -> float:
    """python-control's delay margin in samples: min over gain crossovers of PM / w_gc."""
    gm, pm, sm, wpc, wgc, wms = control.stability_margins(loop, returnall=True)
    margins = [np.radians(p) % (2 * np.pi) / w for p, w in zip(pm, wgc, strict=True) if w > 0]
    return min(margins) / T


@needs_control
@pytest.mark.parametrize("name", ["spring_damper", "delay_5ms", "damper", "bare_spring",
                                  "stiff_light"])
def test_delay_margin_of_python_control_is_hapfids_largest_stable_delay(name):
    # hapfid: the largest k with every delay 0..k samples stable (Schur-Cohn over k).
    # python-control: the Nyquist crossing of the loop without delay, PM / w_gc.
    scene = make_scene(**{**SCENES[name], "delay_s": 0.0})
    T = scene.sample_period_s
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # 'frd' fallback notes
        samples = delay_margin_samples(discrete_loop(scene).loop_gain, T)
    assert samples % 1 > 1e-6 and samples % 1 < 1 - 1e-6, "on an integer: ambiguous"
    assert largest_delay_s(scene) == pytest.approx(math.floor(samples) * T, abs=T * 1e-9)


@needs_control
@pytest.mark.parametrize("name", ["spring_damper", "delay_5ms", "stiff_light", "unstable_20ms"])
def test_gain_margin_puts_the_largest_pole_on_the_unit_circle(name):
    scene = make_scene(**SCENES[name])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        gm = control.stability_margins(discrete_loop(scene).loop_gain)[0]
    assert np.isfinite(gm)
    rho = max_pole_modulus(scene, scene.K * gm, scene.B * gm)
    assert rho == pytest.approx(1.0, abs=1e-8)
    # and the verdicts agree: stable iff the loop can take more gain
    assert (gm > 1) == hapfid.theory.is_stable(scene)


@needs_control
@pytest.mark.parametrize("model", ["continuous", "hybrid"])
def test_impedance_frd_is_closed_loop_impedance(model):
    scene = make_scene(delay_s=0.005)
    w = nyquist_grid(scene, n=50)
    frd = impedance_frd(scene, w, model)
    np.testing.assert_array_equal(frd.omega, w)
    np.testing.assert_array_equal(frd.frdata[0, 0], hapfid.closed_loop_impedance(scene, w,
                                                                                  model))
    assert frd.input_labels == ["v"] and frd.output_labels == ["f"]


@needs_control
def test_impedance_frd_keeps_the_delay_exact():
    # exp(-jw t_d) exactly: the environment's term is turned by a pure phase, nothing else.
    w = np.geomspace(1, 1000, 40)
    kw = dict(cutoff_rad_s=None, sampling=False)
    a = impedance_frd(make_scene(delay_s=0.0, **kw), w).frdata[0, 0]
    b = impedance_frd(make_scene(delay_s=0.01, **kw), w).frdata[0, 0]
    environment = 50.0 / (1j * w) + 1.0
    device = a - environment
    np.testing.assert_allclose(b, device + environment * np.exp(-1j * w * 0.01), rtol=1e-13)


@needs_control
def test_discrete_loop_refuses_an_unsampled_scene():
    with pytest.raises(hapfid.SceneError, match="sampling"):
        discrete_loop(make_scene(sampling=False))


@needs_control
def test_frequency_response_to_control_keeps_the_trusted_band():
    scene = make_scene(delay_s=0.005)
    response = hapfid.estimate_impedance(hapfid.simulate(scene, 6.0, seed=2))
    frd = response.to_control()
    np.testing.assert_array_equal(frd.omega, response.omega[response.trusted])
    np.testing.assert_array_equal(frd.frdata[0, 0], response.Z[response.trusted])
    everything = response.to_control(trusted_only=False)
    assert everything.omega.size == response.omega.size


# --- pandas: to_frame, parquet, from_frame ---------------------------------------------------
def roundtrip(frame: pd.DataFrame, tmp_path) -> pd.DataFrame:
    path = tmp_path / "table.parquet"
    frame.to_parquet(path)
    back = pd.read_parquet(path)
    pd.testing.assert_frame_equal(back, frame, check_exact=True)
    assert back.attrs == frame.attrs
    units = frame.attrs["units"]
    assert set(units) == set(frame.columns), "every column has its unit"
    return back


@pytest.fixture(scope="module")
def results():
    scene = make_scene(delay_s=0.005)
    capture = hapfid.simulate(scene, 6.0, seed=3)
    response = hapfid.estimate_impedance(capture)
    w = np.geomspace(1, 500, 60)
    effective = hapfid.effective_impedances(hapfid.closed_loop_impedance(scene, w), w)
    from hapfid.characterize import characterize_scene

    return {
        "scene": hapfid.load_scene(ROOT / "config" / "scenes" / "fig07_spring_damper_delay.yaml"),
        "response": response,
        "effective": effective,
        "fit": characterize_scene(scene, (1.0, 100.0), 120),
        "sysid": hapfid.identify_mbk(capture),
        "margin": hapfid.stability_report(scene),
        "margin_unsampled": hapfid.stability_report(make_scene(sampling=False)),
    }


def test_scene_roundtrip(results, tmp_path):
    scene = results["scene"]
    back = hapfid.Scene.from_frame(roundtrip(scene.to_frame(), tmp_path))
    assert back == [scene] and back[0].variant_specs == scene.variant_specs
    assert back[0].sha256() == scene.sha256()


def test_frequency_response_roundtrip(results, tmp_path):
    r = results["response"]
    back = hapfid.FrequencyResponse.from_frame(roundtrip(r.to_frame(), tmp_path))
    for name in ("omega", "Z", "se", "coherence", "trusted", "untrusted_why"):
        np.testing.assert_array_equal(getattr(back, name), getattr(r, name))
    assert back.n_averages == r.n_averages
    assert back.settings == {**r.settings, "n_averages": r.n_averages}


def test_effective_impedances_roundtrip(results, tmp_path):
    e = results["effective"]
    frame = e.to_frame()
    assert frame.attrs["units"]["ES"] == "N/m" and frame.attrs["units"]["EM"] == "kg"
    back = hapfid.EffectiveImpedances.from_frame(roundtrip(frame, tmp_path))
    np.testing.assert_array_equal(back.phase_deg, e.phase_deg)
    for name, values in e.values.items():
        np.testing.assert_array_equal(back.values[name], values)


def test_mbk_fit_roundtrip(results, tmp_path):
    fit = results["fit"]
    frame = pd.concat([fit.to_frame(), fit.to_frame()], ignore_index=True)
    assert frame.attrs["units"]["B_Ns_per_m"] == "N s/m"  # concat keeps equal attrs
    back = hapfid.MBKFit.from_frame(roundtrip(frame, tmp_path))
    assert back == [fit, fit]


def test_mbk_estimate_roundtrip(results, tmp_path):
    est = results["sysid"]
    back = hapfid.MBKEstimate.from_frame(roundtrip(est.to_frame(), tmp_path))
    assert back == [est]


@pytest.mark.parametrize("key", ["margin", "margin_unsampled"])
def test_stability_report_roundtrip(results, tmp_path, key):
    from hapfid.theory.stability import StabilityReport

    report = results[key]
    frame = roundtrip(report.to_frame(), tmp_path)
    (back,) = StabilityReport.from_frame(frame)
    assert repr(back) == repr(report) and back.poles == report.poles
    assert back.to_dict() == report.to_dict() or math.isnan(report.max_pole_modulus)
    if report.largest_delay_s is not None:
        assert frame.loc[0, "largest_delay_s"] == report.largest_delay_s


def test_written_estimates_read_back_as_written(results, tmp_path):
    # The workflow's own parquet writer (provenance in the metadata) keeps the table too.
    from hapfid.condition import read_estimate, write_estimate

    r = results["response"]
    path = write_estimate(r, tmp_path / "estimate.parquet", {"rule": "test"})
    back = read_estimate(path)
    np.testing.assert_array_equal(back.Z, r.Z)
    pd.testing.assert_frame_equal(pd.read_parquet(path), r.to_frame(), check_exact=True)


# --- notebooks ------------------------------------------------------------------------------
@pytest.mark.parametrize("key", ["scene", "response", "fit", "sysid", "margin"])
def test_main_results_have_a_concise_repr_and_an_html_one(results, key):
    obj = results[key]
    text = repr(obj)
    assert len(text) < 400 and "array(" not in text and "\n" not in text
    html = obj._repr_html_()
    assert html.startswith("<table>") and "</table>" in html


def test_public_plotting_functions_return_matplotlib_figures(results):
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure

    from hapfid import plots
    from hapfid.atlas import accuracy_atlas
    from hapfid.plots import block_diagram
    from hapfid.plots.atlas import atlas_figure
    from hapfid.sweep import characterize_chunk

    scene = make_scene(delay_s=0.005)
    w = np.geomspace(1, 500, 80)
    Z = hapfid.closed_loop_impedance(scene, w)
    curve = plots.Curve("Z", Z, hapfid.effective_impedances(Z, w))
    grid = {"effects.delay.delay_s": [0.0, 0.005], "environment.stiffness_N_per_m": [30, 60]}
    table = characterize_chunk(scene, grid, 0, 4, band_rad_s=(1.0, 100.0), n_points=60)
    made = {
        "bode_effective": lambda: plots.bode_effective(scene, n_points=200),
        "bode_effective_figure": lambda: plots.bode_effective_figure([curve]),
        "theory_figure": lambda: plots.theory_figure(scene, n_points=200),
        "estimate_figure": lambda: plots.estimate_figure([("run", scene, results["response"])]),
        "block_diagram_figure": lambda: plots.block_diagram_figure(scene),
        "sweep_figure": lambda: plots.sweep_figure(table),
        "virtual_environments_figure": block_diagram.virtual_environments_figure,
        "atlas_figure": lambda: atlas_figure(accuracy_atlas(
            scene, [20.0, 80.0], [0.5, 2.0], band_rad_s=(1.0, 100.0), n_points=40,
            workers=1)),
    }
    # every public figure function of hapfid.plots and its modules
    drawn = {"bode_effective"}
    for info in pkgutil.iter_modules(plots.__path__):
        module = importlib.import_module(f"hapfid.plots.{info.name}")
        drawn |= {n for n in module.__all__ if n.endswith("_figure")} - {"save_figure"}
    assert drawn <= set(made), f"no check for {drawn - set(made)}"
    for name, make in made.items():
        fig = make()
        assert isinstance(fig, Figure), name
        plt.close(fig)


def test_perception_statistics_roundtrip(tmp_path):
    from hapfid.perception import (
        ExperimentStatistics,
        PerceptualModel,
        analyze,
        assemble_trials,
        synthesize_trials,
    )
    from hapfid.perception.planning import DEFAULT_LEVELS, DEFAULT_MODELS, design_theory

    theories = [design_theory(name, DEFAULT_LEVELS[name], values) for name, values in
                (("delay_damping", [1.5, 1.4, 1.3, 1.2, 1.1, 1.0]),
                 ("cutoff_damping", [0.6, 0.7, 1.0, 1.2, 1.4, 1.5]))]
    theory = pd.concat(theories, ignore_index=True)
    model = PerceptualModel(participants=6, trials_per_level=2, seed=5, start_bias_steps=0.5,
                            experiments={n: DEFAULT_MODELS[n] for n in
                                         ("delay_damping", "cutoff_damping")})
    stats = analyze(assemble_trials(synthesize_trials(theory, model), theory))
    frame = pd.concat([s.to_frame() for s in stats.values()], ignore_index=True)
    back = ExperimentStatistics.from_frame(roundtrip(frame, tmp_path))
    assert back == list(stats.values())


def test_participant_aware_statistics_roundtrip(tmp_path):
    from hapfid.perception import PerceptualModel, assemble_trials, synthesize_trials
    from hapfid.perception.mixed import ParticipantStatistics, analyze_participants
    from hapfid.perception.planning import DEFAULT_LEVELS, DEFAULT_MODELS, design_theory

    theory = pd.concat([design_theory(name, DEFAULT_LEVELS[name], values) for name, values in
                        (("delay_damping", [1.5, 1.4, 1.3, 1.2, 1.1, 1.0]),
                         ("cutoff_damping", [0.2, 0.3, 1.3, 1.5, 1.6, 1.6]))],
                       ignore_index=True)
    model = PerceptualModel(participants=6, trials_per_level=2, seed=5, start_bias_steps=0.5,
                            experiments={n: DEFAULT_MODELS[n] for n in
                                         ("delay_damping", "cutoff_damping")})
    stats = analyze_participants(assemble_trials(synthesize_trials(theory, model), theory),
                                 mixedlm=False)
    frame = pd.concat([s.to_frame() for s in stats.values()], ignore_index=True)
    back = ParticipantStatistics.from_frame(roundtrip(frame, tmp_path))
    assert back == list(stats.values())
