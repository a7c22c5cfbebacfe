"""Derived inputs: the causal slope of the speed, the same offline and streaming."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hdvmass.dataprep.derived import CausalSlope, add_derived, causal_slope, slope_samples, source_columns
from hdvmass.dataprep.prepare import prepare_sequences
from hdvmass.errors import ConfigError


@given(st.floats(-2.0, 2.0), st.floats(0.0, 30.0), st.sampled_from([2, 3, 5, 9]), st.sampled_from([10.0, 100.0]))
def test_the_slope_of_a_ramp_is_its_rate_from_the_second_sample(accel_mps2, v0_mps, window, rate_hz):
    t = np.arange(40) / rate_hz
    a = causal_slope((v0_mps + accel_mps2 * t)[None], rate_hz, window)[0]
    assert a[0] == 0.0  # no history
    np.testing.assert_allclose(a[1:], accel_mps2, atol=1e-9)


@settings(max_examples=30)
@given(st.integers(0, 2**31 - 1), st.sampled_from([2, 4, 5, 8]))
def test_each_sample_is_the_least_squares_line_through_the_samples_before_it(seed, window):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(3, 25))
    a = causal_slope(x, 10.0, window)
    t = np.arange(25) / 10.0
    for j in range(1, 25):
        lo = max(0, j - window + 1)
        for r in range(3):
            assert a[r, j] == pytest.approx(np.polyfit(t[lo:j + 1], x[r, lo:j + 1], 1)[0], abs=1e-9)


@settings(max_examples=20)
@given(st.integers(0, 2**31 - 1))
def test_the_streaming_slope_equals_the_batch_one(seed):
    x = np.random.default_rng(seed).normal(20.0, 1.0, 60)
    stream = CausalSlope(10.0, 0.4)
    streamed = np.array([stream.update(v) for v in x])
    np.testing.assert_allclose(streamed, causal_slope(x[None], 10.0, slope_samples(0.4, 10.0))[0], atol=1e-9)
    stream.reset()
    assert stream.update(5.0) == 0.0


def test_derived_features_name_their_source_and_refuse_a_missing_one():
    assert source_columns(["speed_mps", "accel_from_speed_mps2", "pedal_pct"]) == ["speed_mps", "pedal_pct"]
    assert source_columns(["accel_from_speed_mps2"]) == ["speed_mps"]
    with pytest.raises(ConfigError, match="'speed_mps'"):
        add_derived({"pedal_pct": np.zeros((1, 5))}, ["accel_from_speed_mps2"], 10.0)
    with pytest.raises(ConfigError, match="window_s = 0"):
        slope_samples(0.0, 10.0)


def test_prepared_windows_carry_the_slope_of_the_whole_run():
    # one 20 s run accelerating at 0.3 m/s^2 at 100 Hz, cut into 10 s windows at 10 Hz
    rate = 100.0
    t = np.arange(2000) / rate
    df = pd.DataFrame({"scenario_id": 0, "t_s": t, "speed_mps": 17.0 + 0.3 * t, "mass_kg": 9000.0,
                       "engine_torque_nm": 500.0})
    sc = pd.DataFrame({"scenario_id": [0], "split": ["train"]})
    out = prepare_sequences(df, sc, ["accel_from_speed_mps2", "engine_torque_nm"], rate, 10.0, 10.0, "ramp")
    assert "speed_mps" not in out.columns  # a source that is not a feature stays out
    second = out[out["window_id"] == 1]["accel_from_speed_mps2"].to_numpy()
    # the second window has the first one as history: the slope is right from its first sample
    np.testing.assert_allclose(second[:-5], 0.3, atol=1e-3)
