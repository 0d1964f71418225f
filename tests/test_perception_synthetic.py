"""Synthetic participants: the paper's design, seeded, centred on the characterized values."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from perception_support import config, model, theory

from hapfid.perception import (
    PerceptualModel,
    assemble_trials,
    participant_means,
    synthesize_trials,
)


@pytest.fixture(scope="module")
def layer() -> pd.DataFrame:
    return theory()


def test_design_matches_the_paper(layer):
    trials = assemble_trials(synthesize_trials(layer, model()), layer)
    assert len(trials) == 2 * 6 * 3 * 16  # 36 trials for each of 16 participants
    for _, rows in trials.groupby(["experiment", "participant"]):
        assert sorted(rows["trial_order"]) == list(range(1, 13))
        for _, cell in rows.groupby("condition"):
            assert sorted(cell["start_extreme"]) == ["high", "low"]
    # levels are in a random order: participants do not share one sequence
    firsts = trials[trials["trial_order"] == 1].groupby("experiment")["condition"].nunique()
    assert (firsts > 1).all()


def test_same_seed_same_trials_other_seed_other_trials(layer):
    a = synthesize_trials(layer, model(seed=11))
    b = synthesize_trials(layer, model(seed=11))
    c = synthesize_trials(layer, model(seed=12))
    pd.testing.assert_frame_equal(a, b)
    assert not a["adjusted_value"].equals(c["adjusted_value"])


def test_each_experiment_has_its_own_stream(layer):
    both = synthesize_trials(layer, model(seed=3))
    alone = synthesize_trials(layer, model(seed=3, only=["delay_damping"]))
    pd.testing.assert_series_equal(
        both[both["experiment"] == "delay_damping"]["adjusted_value"].reset_index(drop=True),
        alone["adjusted_value"].reset_index(drop=True),
    )


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**31),
    weber=st.floats(0.0, 0.5),
    bias=st.floats(0.0, 0.4),
    start_steps=st.floats(0.0, 3.0),
)
def test_settings_lie_on_the_tunable_grid_within_its_range(seed, weber, bias, start_steps):
    m = model(seed=seed, start_bias_steps=start_steps, weber_fraction=weber,
              participant_bias_sd_fraction=bias, participants=4)
    trials = synthesize_trials(theory(), m)
    for name, spec in m.experiments.items():
        v = trials.loc[trials["experiment"] == name, "adjusted_value"].to_numpy()
        assert v.min() >= spec.start_low and v.max() <= spec.start_high
        k = (v - spec.start_low) / spec.step
        np.testing.assert_allclose(k, np.round(k), rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", ["delay_stiffness", "delay_damping", "cutoff_damping"])
def test_settings_centre_on_the_characterized_value(layer, name):
    # Many participants and a fine grid: the mean setting per level is the theory value.
    m = model(participants=2000, seed=5, only=[name], step=0.01, start_low=0.0)
    trials = assemble_trials(synthesize_trials(layer, m), layer)
    means = trials.groupby("condition")["adjusted_value"].mean()
    want = layer.set_index("condition")["value"].reindex(means.index)
    np.testing.assert_allclose(means, want, rtol=0.01, atol=0.01)


@pytest.mark.parametrize("name", ["delay_stiffness", "delay_damping"])
def test_start_extremes_pull_settings_apart_by_whole_steps(layer, name):
    # Without noise, a setting from the low start is n steps below the match and one from the
    # high start n steps above it: after quantization exactly 2 n steps apart.
    m = model(only=[name], weber_fraction=0.0, participant_bias_sd_fraction=0.0,
              start_bias_steps=2.0, participants=3)
    trials = assemble_trials(synthesize_trials(layer, m), layer)
    wide = trials.pivot_table(index=["participant", "condition"], columns="start_extreme",
                              values="adjusted_value")
    np.testing.assert_allclose(wide["high"] - wide["low"], 4 * m.experiments[name].step,
                               rtol=0, atol=1e-9)


def test_participant_bias_is_shared_across_levels(layer):
    # With no Weber noise, no start bias and a fine grid, each participant's settings are a
    # fixed multiple of the theory values.
    m = model(only=["delay_damping"], weber_fraction=0.0, start_bias_steps=0.0, step=1e-3,
              participants=8)
    means = participant_means(assemble_trials(synthesize_trials(layer, m), layer))
    ratio = means.merge(layer[["condition", "value"]], on="condition", suffixes=("", "_theory"))
    ratio["r"] = ratio["value"] / ratio["value_theory"]
    spread = ratio.groupby("participant")["r"].agg(["min", "max"])
    np.testing.assert_allclose(spread["min"], spread["max"], rtol=2e-3)
    assert spread["min"].std() > 0.05  # and the multiples differ between participants


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"trials_per_level": 3}, "even"),
        ({"participants": 1}, ">= 2"),
        ({"unit": "Ns/m", "only": ["delay_stiffness"]}, "adjusts N/m"),
        ({"step": 0.35, "only": ["delay_damping"]}, "whole number of steps"),
        ({"start_high": 0.0, "only": ["delay_damping"]}, "start_high > start_low"),
    ],
)
def test_bad_model_parameters_are_refused(change, message):
    with pytest.raises(ValueError, match=message):
        model(**change)


def test_config_lacking_a_key_is_refused():
    cfg = config()
    del cfg["seed"]
    with pytest.raises(ValueError, match="lacks 'seed'"):
        PerceptualModel.from_config(cfg)
