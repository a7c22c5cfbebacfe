"""JSON without NaN: a metric that could not be measured (nothing flagged, precision 0/0) is written as null.

``json.dumps`` writes NaN and Infinity as bare tokens, which no strict JSON
reader (``jq``, JavaScript, DVC's metrics diff) accepts.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["finite_or_none"]


def finite_or_none(value: Any) -> Any:
    """``value`` with every non-finite float, in nested dicts, lists and tuples, replaced by None."""
    if isinstance(value, dict):
        return {k: finite_or_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_or_none(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value
