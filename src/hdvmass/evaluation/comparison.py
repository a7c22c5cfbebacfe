"""`reports/thesis_comparison.md`: each number the thesis reports beside ours."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from hdvmass.evaluation.thesis_values import THESIS_VALUES, ThesisValue


def lookup(metrics: Mapping[str, Any], dotted: str) -> float | None:
    """``metrics["a"]["b"]`` for ``"a.b"``; None when a level is missing (a network the profile lacks)."""
    node: Any = metrics
    for part in dotted.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return None
        node = node[part]
    return float(node) if isinstance(node, (int, float)) and not isinstance(node, bool) else None


def _fmt(value: float, unit: str) -> str:
    if not math.isfinite(value):
        return "n/a"
    return f"{value:.0f}" if unit == "" else f"{value:.2f} {unit}"


def comparison_rows(metrics: Mapping[str, Any], values: tuple[ThesisValue, ...] = THESIS_VALUES) -> list[dict[str, str]]:
    rows = []
    for tv in values:
        ours = lookup(metrics, tv.metric)
        thesis = ("< " if tv.relation == "<" else "~ " if tv.relation == "~" else "") + _fmt(tv.value, tv.unit)
        if ours is None:
            rows.append({"quantity": tv.quantity, "source": tv.source, "thesis": thesis, "ours": "not run",
                         "difference": "", "metric": tv.metric, "floor": ""})
            continue
        o = ours * tv.scale
        floor = lookup(metrics, tv.floor) if tv.floor else None
        if tv.relation == "<":
            diff = "meets the bound" if o < tv.value else f"misses by {o - tv.value:.2f} pp"
        else:
            d = o - tv.value
            diff = ("+" if d >= 0 else "") + (f"{d:.0f}" if tv.unit == "" else f"{d:.2f} {'pp' if tv.unit == '%' else tv.unit}")
        rows.append({"quantity": tv.quantity, "source": tv.source, "thesis": thesis, "ours": _fmt(o, tv.unit),
                     "difference": diff, "metric": tv.metric,
                     "floor": "" if floor is None else ("≥ " if tv.floor_is_bound else "") + _fmt(floor, "%")})
    return rows


def comparison_markdown(metrics: Mapping[str, Any], profile: str) -> str:
    lines = [
        "# Thesis comparison",
        "",
        f"Written by the `evaluate` stage (profile `{profile}`) from `reports/metrics.json`; the thesis's values",
        "are from chapters 4-5 (`hdvmass.evaluation.thesis_values`). pp: percentage points. A `<` value is a",
        "bound the thesis states for every case; ours is the worst case.",
        "",
        "Torque gain floor: the simulator draws a gain error g per run for the engine torque the ECU reports",
        "(2 % std); no input reveals it. An exact least-squares estimator trusting that torque errs by |g| k on a",
        "window, k = sum(F_t a) / (m sum(a^2)) from the simulator's true traction force and acceleration (about 1",
        "under hard acceleration, about 2 at 0.2 m/s^2; `hdvmass.evaluation.torque_floor`). The column gives the",
        "largest |g| k among the windows behind a figure; `>=` marks |g| alone (k = 1), a lower bound. A learned",
        "estimator can land below it: trained over many gain draws, it weighs the torque against what else it",
        "has learnt (the rolling resistance, the engine speed, its range of masses). The RLS can too, where a",
        "bias of its own has the other sign to g (tyre slip reads the mass low; README, \"Two regressor terms\").",
        "",
        "| quantity | thesis | ours | difference | torque gain floor | thesis source | metric |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in comparison_rows(metrics):
        lines.append(f"| {r['quantity']} | {r['thesis']} | {r['ours']} | {r['difference']} | {r['floor']} | "
                     f"{r['source']} | `{r['metric']}` |")
    return "\n".join(lines) + "\n"
