"""Reports are strict JSON: an undefined metric is null, not NaN."""

import json
import math

import numpy as np

from hdvmass.io.json_safe import finite_or_none


def test_non_finite_floats_become_null_at_any_depth():
    value = {"precision": float("nan"), "runs": [1.0, np.float32("inf"), {"x": np.float64("-inf")}],
             "pair": (np.float64(2.5), math.nan), "name": "thesis", "n": 3}
    out = finite_or_none(value)
    assert out == {"precision": None, "runs": [1.0, None, {"x": None}], "pair": [2.5, None], "name": "thesis", "n": 3}
    text = json.dumps(out)
    assert "NaN" not in text and "Infinity" not in text


def test_finite_values_are_unchanged():
    value = {"a": [0.0, -1.5, 1e300], "b": {"c": np.float64(0.25)}, "d": None, "e": True}
    out = finite_or_none(value)
    assert out == {"a": [0.0, -1.5, 1e300], "b": {"c": 0.25}, "d": None, "e": True}
    assert type(out["b"]["c"]) is float
