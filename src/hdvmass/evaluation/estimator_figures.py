"""Matplotlib figures of the learned estimators in the spirit of thesis figures 5.4-5.7 and 5.10-5.13."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from hdvmass.evaluation.figures import _save  # noqa: E402


def test_window_figure(out_dir: Path, table: pd.DataFrame, accel_column: str = "accel_mps2") -> Path:
    """Figure 5.3: the WLTC test window T1-T6, speed, pedal and acceleration for the lightest and heaviest load.

    ``accel_column``: the acceleration the networks read (the accelerometer or the slope of the speed).
    """
    fig, ax = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    masses = sorted(table["mass_kg"].unique())
    for m, style in ((masses[0], "C0"), (masses[-1], "C3")):
        run = table[table["mass_kg"] == m].sort_values("t_s")
        label = f"{m / 1000:.1f} t"
        ax[0].plot(run["t_s"], run["speed_mps"] * 3.6, style, lw=1, label=label)
        ax[1].plot(run["t_s"], run["pedal_pct"], style, lw=1)
        ax[2].plot(run["t_s"], run[accel_column], style, lw=1)
    for seg, part in table.groupby("segment"):
        lo, hi = float(part["t_s"].min()), float(part["t_s"].max())
        for a in ax:
            a.axvspan(lo, hi, color="0.93" if int(seg) % 2 else "0.85", zorder=0)
        ax[0].text((lo + hi) / 2, ax[0].get_ylim()[1], f"T{int(seg)}", ha="center", va="bottom", fontsize=8)
    ax[0].set_ylabel("speed [km/h]")
    ax[0].legend(fontsize=8, loc="lower right")
    ax[1].set_ylabel("pedal [%]")
    ax[2].set_ylabel("acceleration [m/s2]" + ("\n(slope of the speed)" if accel_column != "accel_mps2" else ""))
    ax[2].set_xlabel("WLTC class 2 time [s]")
    fig.suptitle("Truck test window T1-T6 on the WLTC class 2 cycle (cf. thesis fig. 5.3)", y=1.0)
    return _save(fig, out_dir / "truck_test_window.png")


def truck_test_figure(out_dir: Path, name: str, mass_kg: np.ndarray, mass_hat_kg: np.ndarray,
                      segment: np.ndarray) -> Path:
    """Figures 5.4-5.7: estimate against the true load, one panel per segment T1-T6, +-5 % band."""
    segs = sorted(int(s) for s in np.unique(segment))
    fig, axes = plt.subplots(2, 3, figsize=(11, 6.5), sharex=True, sharey=True, squeeze=False)
    lo, hi = float(mass_kg.min()) / 1000, float(mass_kg.max()) / 1000
    line = np.array([lo, hi])
    for ax, s in zip(axes.ravel(), segs):
        sel = segment == s
        ax.fill_between(line, line * 0.95, line * 1.05, color="0.88", label="+-5 %")
        ax.plot(line, line, "k", lw=0.8)
        e = np.abs(mass_hat_kg[sel] - mass_kg[sel]) / mass_kg[sel] * 100
        ax.plot(mass_kg[sel] / 1000, mass_hat_kg[sel] / 1000, "o", ms=3, color="C3" if e.max() > 5 else "C0")
        ax.set_title(f"T{s}: mean {e.mean():.1f} %, max {e.max():.1f} %", fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("true mass [t]")
    for ax in axes[:, 0]:
        ax.set_ylabel("estimated mass [t]")
    axes[0, 0].legend(fontsize=7, loc="upper left")
    fig.suptitle(f"{name} on the WLTC class 2 test window, loads in its range (cf. thesis figs. 5.4-5.7)")
    return _save(fig, out_dir / f"estimator_{name}_truck_test.png")


def training_curves_figure(out_dir: Path, name: str, history: Mapping[str, list[float]]) -> Path:
    """Figure 5.10: training and validation error per epoch (the training curve runs with dropout on)."""
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    ep = history["epoch"]
    if "train_mape_pct" in history:
        ax[0].plot(ep, history["train_mape_pct"], label="training (dropout on)")
    ax[0].plot(ep, history["val_mape_pct"], label="validation")
    ax[0].set_ylabel("mean abs error [%]")
    ax[0].set_yscale("log")
    ax[0].legend()
    ax[1].plot(ep, history["train_loss"], label="training")
    ax[1].plot(ep, history["val_loss"], label="validation")
    ax[1].set_yscale("log")
    ax[1].set_ylabel("loss (MSE, scaled)")
    ax[1].set_xlabel("epoch")
    fig.suptitle(f"Estimator {name}: training and validation error (cf. thesis fig. 5.10)")
    return _save(fig, out_dir / f"estimator_{name}_training.png")


def bus_windows_figure(out_dir: Path, which: str, mass_kg: np.ndarray, mass_hat_kg: np.ndarray,
                       figure: str) -> Path:
    """Figures 5.11 (validation) and 5.13 (test): estimate per window, windows sorted by true mass."""
    order = np.argsort(mass_kg, kind="stable")
    e = np.abs(mass_hat_kg - mass_kg) / mass_kg * 100
    fig, ax = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    ax[0].plot(mass_kg[order] / 1000, "k", lw=1.2, label="true")
    ax[0].plot(mass_hat_kg[order] / 1000, ".", ms=3, color="C0", label="estimate")
    ax[0].set_ylabel("mass [t]")
    ax[0].legend(fontsize=8)
    ax[1].plot(e[order], ".", ms=3, color="C3")
    ax[1].axhline(5, color="0.5", lw=0.8, ls="--")
    ax[1].set_ylabel("abs error [%]")
    ax[1].set_xlabel("window (sorted by true mass)")
    fig.suptitle(f"Bus estimator on the {which} windows: mean {e.mean():.2f} %, max {e.max():.1f} % "
                 f"(cf. thesis fig. {figure})")
    return _save(fig, out_dir / f"estimator_bus_{which}.png")


def error_vs_load_figure(out_dir: Path, per_network: Mapping[str, pd.DataFrame]) -> Path:
    """Mean and max abs error in T1-T4 against the load, one colour per network.

    ``per_network``: name -> table with columns true_mass_t, t1_t4_mean_pct, t1_t4_max_pct.
    """
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for i, (name, t) in enumerate(per_network.items()):
        ax.plot(t["true_mass_t"], t["t1_t4_mean_pct"], "-o", ms=2.5, color=f"C{i}", label=f"{name} mean")
        ax.plot(t["true_mass_t"], t["t1_t4_max_pct"], "--", lw=0.8, color=f"C{i}", label=f"{name} max")
    ax.axhline(5, color="k", lw=0.8)
    ax.set_xlabel("true mass [t]")
    ax.set_ylabel("abs error in T1-T4 [%]")
    ax.legend(fontsize=7, ncol=2)
    fig.suptitle("Truck estimators: error against load, WLTC T1-T4")
    return _save(fig, out_dir / "estimator_error_vs_load.png")
