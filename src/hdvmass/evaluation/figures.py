"""Matplotlib figures in the spirit of the thesis's figures 4.4-4.6 (PNG, no display needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def supervisor_figures(out_dir: Path, variant: str, history, x_test, y_test, p_test, arr, norm, inputs, thr,
                       wltc) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    # figure 4.4: training and validation accuracy (and loss)
    h = history if isinstance(history, dict) else history.to_dict()
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    ax[0].plot(h["epoch"], np.array(h["train_accuracy"]) * 100, label="training")
    ax[0].plot(h["epoch"], np.array(h["val_accuracy"]) * 100, label="validation")
    ax[0].set_ylabel("accuracy [%]")
    ax[0].legend()
    ax[1].plot(h["epoch"], h["train_loss"], label="training")
    ax[1].plot(h["epoch"], h["val_loss"], label="validation")
    ax[1].set_ylabel("loss (BCE)")
    ax[1].set_xlabel("epoch")
    fig.suptitle(f"Supervisor ({variant}): training and validation (cf. thesis fig. 4.4)")
    paths.append(_save(fig, out_dir / f"supervisor_{variant}_training.png"))
    # figure 4.5: RLS reliability on 5 test windows
    n_show = min(5, x_test.shape[0])
    fig, ax = plt.subplots(n_show, 1, figsize=(9, 2.0 * n_show + 1), sharex=True, squeeze=False)
    t = np.arange(x_test.shape[1]) / (x_test.shape[1] / 120.0)
    phys = norm.inverse(x_test[:n_show])
    for i in range(n_show):
        a = ax[i, 0]
        if "mass_hat_kg" in inputs:
            a.plot(t, phys[i, :, inputs.index("mass_hat_kg")] / 1000, "C0", label="RLS m_hat [t]")
            a.set_ylabel("m_hat [t]")
        b = a.twinx()
        b.fill_between(t, 0, y_test[i], color="C2", alpha=0.25, step="mid", label="label (within 3 %)")
        b.plot(t, p_test[i] >= thr, "C3", drawstyle="steps-mid", label="supervisor: reliable")
        b.set_ylim(-0.1, 1.1)
        b.set_yticks([0, 1])
    if ax[0, 0].get_legend_handles_labels()[0]:
        ax[0, 0].legend(loc="upper left", fontsize=7)
    ax[-1, 0].set_xlabel("time in window [s]")
    fig.suptitle(f"RLS reliability on {n_show} test windows ({variant}; cf. thesis fig. 4.5)")
    paths.append(_save(fig, out_dir / f"supervisor_{variant}_test_windows.png"))
    # figure 4.6: RLS estimate with WLTC data at 12 t
    fig, ax = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
    ax[0].plot(wltc["t_s"], wltc["speed_mps"] * 3.6, "k", lw=0.8)
    ax[0].set_ylabel("speed [km/h]")
    ax[1].plot(wltc["t_s"], wltc["gear"], "k", lw=0.8)
    ax[1].set_ylabel("gear")
    m = wltc["mass_kg"]
    ax[2].plot(wltc["t_s"], (wltc["m_rls"] - m) / m * 100, "C0", lw=0.8, label="RLS")
    ax[2].plot(wltc["t_s"], (wltc["m_sup"] - m) / m * 100, "C3", lw=1.2, label="LSTM-supervised RLS")
    ax[2].fill_between(wltc["t_s"], -3, 3, color="0.85", label="+-3 %")
    ax[2].set_ylim(-30, 30)
    ax[2].set_ylabel("mass error [%]")
    ax[2].set_xlabel("time [s]")
    ax[2].legend(fontsize=8)
    fig.suptitle(f"WLTC class 2 at 12 t ({variant}; cf. thesis fig. 4.6)")
    paths.append(_save(fig, out_dir / f"supervisor_{variant}_wltc.png"))
    return paths


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
