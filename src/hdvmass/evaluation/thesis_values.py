"""The numbers the thesis reports in chapters 4-5, each with where it says so.

Used by :mod:`hdvmass.evaluation.comparison` to put ours beside them. A
bound ("every error below 5 %") is stored as a bound, not as a value; a
figure the thesis only shows as a plot has no entry.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ThesisValue:
    quantity: str      # what is compared, in words
    metric: str        # dotted key of reports/metrics.json holding ours
    value: float       # the thesis's number (or the bound)
    unit: str          # "%" (percent) or "" (a count); shares are compared in percent
    relation: str      # "=" a reported value, "<" an upper bound the thesis states, "~" a round figure
    source: str        # section, table or figure
    scale: float = 1.0  # ours x scale -> the thesis's unit (a 0-1 share x 100 -> %)
    floor: str = ""     # dotted key of the ECU torque gain floor under ours (%), "" where none applies
    floor_is_bound: bool = False  # the floor is |g| alone (k = 1), a lower bound (no truth forces behind it)


THESIS_VALUES: tuple[ThesisValue, ...] = (
    ThesisValue("supervisor accuracy on the test windows", "supervisor.test_accuracy", 93.35, "%", "=",
                "4.4", scale=100.0),
    ThesisValue("supervisor precision on the test windows", "supervisor.test_precision", 92.04, "%", "=",
                "4.4", scale=100.0),
    ThesisValue("LSTM-supervised RLS error, WLTC class 2 at 12 t", "supervised_rls.wltc_12t_max_abs_pct_err_reliable",
                5.0, "%", "=", "4.4, figure 4.6 (\"as good as 5 %\")",
                floor="supervised_rls.wltc_12t_torque_gain_floor_pct", floor_is_bound=True),
    *(ThesisValue(f"N{i} error in T1-T4, max over the loads in R{i}", f"estimator.N{i}.t1_t4_max_abs_pct_err", 5.0,
                  "%", "<", f"5.3, figure 5.{3 + i}", floor=f"estimator.N{i}.t1_t4_torque_gain_floor_max_pct")
      for i in range(1, 5)),
    ThesisValue("bus 2 x 15 LSTM training error, 20 s sequences", "estimator.bus.train_pct_err", 3.0, "%", "=",
                "table 5.3 (15 cells, 0.004, 0.95 / 500)"),
    ThesisValue("bus 2 x 15 LSTM validation error, 20 s sequences", "estimator.bus.val_pct_err", 2.0, "%", "=",
                "table 5.3 (15 cells, 0.004, 0.95 / 500)"),
    ThesisValue("parameters of the 2 x 15 bus LSTM (7 inputs)", "estimator.bus.parameter_count_thesis", 3286.0, "",
                "=", "5.6"),
    ThesisValue("parameters of a 2 x 16 truck LSTM (5 inputs)", "estimator.N1.parameter_count_thesis", 3000.0, "",
                "~", "chapter 7 (\"approximately 3000\")"),
)
