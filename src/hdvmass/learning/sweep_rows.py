"""Rows of the thesis's sweep tables (5.3, 5.4) applied to a training configuration.

A table row fixes the sequence length, the cell, the cells per layer, the
initial learning rate, the drop factor and the drop period. The thesis
trained the bus network for 20000 full-batch epochs (thesis 5.5), so one
iteration was one epoch and its drop periods (100, 500, 1000 iterations)
are fractions of that long run: 500 of 20000 is a drop every 2.5 % of the
training. A run of ``max_epochs`` mini-batch epochs here keeps that
fraction (:func:`scaled_drop_period`): the rate falls by the same factor the
same number of times over the run, e.g. 0.95 every 500 of 20000 iterations
becomes 0.95 every 5 of 200 epochs, both ending at 0.95^40 = 0.13 of the
initial rate.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from hdvmass.errors import ConfigError, reject_unknown_keys

__all__ = ["ROW_BLOCK_KEYS", "ROW_INFO_KEYS", "THESIS_BUS_EPOCHS", "apply_row", "scaled_drop_period"]

# Thesis 5.5: "The network is trained for 20000 epochs" (full batch: 1 iteration per epoch).
THESIS_BUS_EPOCHS = 20000
# Row keys copied into the vehicle block of train_estimator (same names as there).
ROW_BLOCK_KEYS = ("sequence_s", "cell", "hidden_units", "n_layers", "optimiser", "lr_initial", "lr_drop_factor")
# Row keys that only document the row (the thesis's own results), logged beside the run.
ROW_INFO_KEYS = ("thesis_train_error_pct", "thesis_val_error_pct", "drop_period_thesis_iterations")


def scaled_drop_period(period_thesis_iterations: int, max_epochs: int, thesis_epochs: int = THESIS_BUS_EPOCHS) -> int:
    """Drop period in epochs of a ``max_epochs`` run with the thesis's period/length ratio (>= 1)."""
    for name, v in (("drop period", period_thesis_iterations), ("max_epochs", max_epochs),
                    ("thesis_epochs", thesis_epochs)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ConfigError(f"{name} = {v!r}: expected an integer >= 1")
    return max(1, round(period_thesis_iterations * max_epochs / thesis_epochs))


def apply_row(block: Mapping[str, Any], row: Mapping[str, Any], thesis_epochs: int = THESIS_BUS_EPOCHS) -> dict[str, Any]:
    """A copy of the vehicle block with the row's settings (and its scaled drop period) in place."""
    reject_unknown_keys(f"sweep row {dict(row)}", row, set(ROW_BLOCK_KEYS) | set(ROW_INFO_KEYS) | {"lr_drop_period_epochs"})
    out = dict(block)
    for key in ROW_BLOCK_KEYS:
        if key in row:
            out[key] = row[key]
    if "lr_drop_period_epochs" in row:
        out["lr_drop_period_epochs"] = row["lr_drop_period_epochs"]
    elif "drop_period_thesis_iterations" in row:
        out["lr_drop_period_epochs"] = scaled_drop_period(
            int(row["drop_period_thesis_iterations"]), int(out["max_epochs"]), thesis_epochs
        )
    return out
