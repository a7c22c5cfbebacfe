"""The evaluate stage's pure parts: the thesis comparison and the metrics layout."""

from __future__ import annotations

import numpy as np
import pytest

from hdvmass.evaluation.comparison import comparison_markdown, comparison_rows, lookup
from hdvmass.evaluation.thesis_values import THESIS_VALUES, ThesisValue
from hdvmass.io.evaluate import headline_metrics


def test_lookup_follows_dotted_keys_and_misses_softly():
    m = {"estimator": {"N1": {"t1_t4_max_abs_pct_err": 4.2}}, "flag": True}
    assert lookup(m, "estimator.N1.t1_t4_max_abs_pct_err") == 4.2
    assert lookup(m, "estimator.N2.t1_t4_max_abs_pct_err") is None
    assert lookup(m, "flag") is None  # not a number


def test_rows_compare_values_and_bounds():
    values = (
        ThesisValue("acc", "s.acc", 93.35, "%", "=", "4.4", scale=100.0),
        ThesisValue("bound met", "e.a", 5.0, "%", "<", "5.3"),
        ThesisValue("bound missed", "e.b", 5.0, "%", "<", "5.3"),
        ThesisValue("absent", "e.c", 5.0, "%", "<", "5.3"),
    )
    rows = comparison_rows({"s": {"acc": 0.95}, "e": {"a": 4.99, "b": 7.5}}, values)
    assert rows[0]["ours"] == "95.00 %" and rows[0]["difference"] == "+1.65 pp"
    assert rows[1]["difference"] == "meets the bound"
    assert rows[2]["difference"] == "misses by 2.50 pp"
    assert rows[3]["ours"] == "not run"


def test_every_thesis_value_names_a_metric_the_stage_writes():
    sup = {"test": {"accuracy": 0.9, "precision": 0.9, "recall": 0.9},
           "unseen_masses": {"accuracy": 0.5, "precision": 0.5, "recall": 0.1}, "threshold": 0.5,
           "wltc_12t": {"supervised_max_abs_pct_err_reliable": 3.0, "reliable_share": 0.2,
                        "supervised_final_abs_pct_err": 1.0, "rls_final_abs_pct_err": 2.0,
                        "rls_mean_abs_pct_err": 4.0, "torque_gain_error_pct": -2.5,
                        "supervised_max_abs_pct_err_reliable_vs_torque_implied": 0.5,
                        "supervised_p95_abs_pct_err_reliable": 2.0, "supervised_share_within_3pct_reliable": 0.99,
                        "rls_max_abs_pct_err_reliable": 4.0, "average_reliable_s": 60.0}}
    est = {f"N{i}": {"t1_t4_max_abs_pct_err": 1.0, "t1_t4_mean_abs_pct_err": 1.0, "t5_t6_mean_abs_pct_err": 1.0,
                     "t1_t4_torque_gain_floor_max_pct": 2.0, "t1_t4_max_abs_pct_err_vs_torque_implied": 0.5,
                     "parameter_count_thesis": 3569, "segments": {"T1": {}}} for i in range(1, 5)}
    est["bus"] = {"train_pct_err": 1.0, "val_pct_err": 1.0, "test_mean_abs_pct_err": 1.0,
                  "parameter_count_thesis": 3286}
    metrics = headline_metrics({"thesis": sup, "multi_mass": sup}, est)
    assert "segments" not in metrics["estimator"]["N1"]  # nested details stay in evaluate_details.json
    assert metrics["supervised_rls"]["wltc_12t_torque_gain_floor_pct"] == 2.5  # |g|, whatever its sign
    for tv in THESIS_VALUES:
        for key in (tv.metric, tv.floor):
            assert not key or lookup(metrics, key) is not None, key
    md = comparison_markdown(metrics, "test")
    assert md.count("\n| ") == len(THESIS_VALUES) + 1


def test_comparison_puts_the_torque_gain_floor_beside_the_figure():
    values = (ThesisValue("err", "e.err", 5.0, "%", "<", "5.3", floor="e.floor"),
              ThesisValue("bound", "e.err", 5.0, "%", "=", "4.4", floor="e.floor", floor_is_bound=True),
              ThesisValue("count", "e.n", 3.0, "", "=", "5.6"))
    rows = comparison_rows({"e": {"err": 6.0, "floor": 4.25, "n": 3}}, values)
    assert rows[0]["floor"] == "4.25 %"
    assert rows[1]["floor"] == "≥ 4.25 %"
    assert rows[2]["floor"] == ""


def test_wltc_metrics_give_the_spread_over_the_reliable_samples():
    from hdvmass.io.evaluate import wltc_gain_metrics

    m = 12000.0
    err_pct = np.array([0.0, 1.0, 2.0, 4.0, 10.0])
    # the figures are the supervised estimate's (what a user reads), not the RLS's beneath it
    trace = {"m_sup": m * (1 + err_pct / 100), "m_rls": np.full(5, 2 * m), "mass_kg": m,
             "reliable": np.array([True, True, True, True, False])}
    out = wltc_gain_metrics(trace, 0.02)
    assert out["torque_gain_error_pct"] == pytest.approx(2.0)
    assert out["supervised_share_within_3pct_reliable"] == pytest.approx(0.75)  # the 10 % sample is not reliable
    assert out["supervised_p95_abs_pct_err_reliable"] == pytest.approx(np.percentile([0, 1, 2, 4], 95))
    # against m (1 + g): the 4 % sample is 2 % off, the 0 % one 2 % off the other way
    assert out["supervised_max_abs_pct_err_reliable_vs_torque_implied"] == pytest.approx(2.0)
