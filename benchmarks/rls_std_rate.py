"""The sliding-window RLS's statistical std at 100, 25 and 10 Hz: the sensor's model against two alternatives.

The sensor's std_stat is m^2 sqrt(sigma^2 P c) (docs/virtual_load_sensor.md,
"Uncertainty"): sigma^2 the residual variance, c the derivative window in
samples, chosen at 100 Hz. On slower logs it grows as 1/sqrt(rate) while the
estimate does not move (``sensor_sample_rate.py``). This script puts two
rate-free alternatives beside it, computed from the same residuals, for a
later change of the model to start from:

* ``batch means``: sigma^2 c replaced by the long-run variance of the
  residuals, c_B times the variance of their means over blocks of c_B used
  samples (B = 0.5 / 1 / 2 s), exponentially weighted over the window's 2 min;
* ``batch means + offset``: the same, and in quadrature the mass error a
  constant force error would leave in the fit through the origin,
  m delta sum(phi) / sum(phi^2) over the window, delta the vehicle's offset
  prior (``RlsSensorConfig.offset_prior``, 0.0092 m/s^2 for the truck).

Each is judged on the final estimate of top-gear press-and-release drives
(600 s; ECU torque errors on, and off for the exact-torque set) by the error
with the run's torque gain removed: the share of runs inside +-2 std and the
mean std, per rate. Experiment only; the sensor's model is unchanged.

    python benchmarks/rls_std_rate.py [--n 40] [--n-exact 20] [--json benchmarks/results/rls_std_rate.json]

About 20 s.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import yaml
from scipy.signal import lfilter

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from hdvmass.estimation import rls  # noqa: E402
from hdvmass.physics.effects import Effects  # noqa: E402
from hdvmass.physics.vehicle import VehicleParams  # noqa: E402
from hdvmass.sensor import batch  # noqa: E402
from hdvmass.sensor.config import RlsSensorConfig  # noqa: E402
from hdvmass.sensor.log_check import check_log  # noqa: E402
from hdvmass.sensor.simlogs import random_pedal_logs  # noqa: E402

RATES_HZ = (100, 25, 10)
BLOCKS_S = (0.5, 1.0, 2.0)


def residuals(log, veh: VehicleParams, cfg: RlsSensorConfig):
    """The sensor's sliding-window RLS over ``log`` (no offset correction): a-priori residuals, used samples,
    P of theta, the mass and the regressor, each (T,) - the arithmetic of hdvmass.sensor.batch.rls_core."""
    sel = batch.rls_selection(log, veh, cfg)
    use = sel.use
    r_cfg = cfg.rls(log.rate_hz)
    phi = np.where(use[None], sel.reg.phi_n, 0.0)
    y = np.where(use[None], sel.reg.y_mps2, 0.0)
    res = rls.run(r_cfg, phi, y)
    th_prev = np.r_[r_cfg.theta0[0], res.theta_hat[0][:-1]]
    e = np.where(use, y[0] - phi[0] * th_prev, 0.0)
    return e, use, res.p_cov[0], np.asarray(res.mass_kg[0]), phi[0]


def batch_means_lrv(e_used: np.ndarray, block: int, memory_blocks: float) -> float:
    """c_B x the variance of the means of blocks of ``block`` residuals, weighted towards the latest blocks."""
    nb = e_used.size // block
    if nb == 0:
        return float("nan")
    s = e_used[e_used.size - nb * block:].reshape(nb, block).sum(axis=1)
    lam = 1.0 - 1.0 / max(memory_blocks, 1.0)
    w = lam ** np.arange(nb)[::-1]
    return float((w * s * s / block).sum() / w.sum())


def run_set(logs, veh: VehicleParams, cfg: RlsSensorConfig) -> dict:
    delta = cfg.offset_prior(veh)
    out: dict = {}
    for rate in RATES_HZ:
        rows = []
        for df, sc in logs:
            log = check_log(df.iloc[:: 100 // rate].reset_index(drop=True), veh, batch.rls_required(cfg), "log", 0.2)
            e, use, p1, mass, phi = residuals(log, veh, cfg)
            last = int(np.flatnonzero(use)[-1])
            m_hat = float(mass[last])
            err = m_hat / (float(sc["mass_kg"]) * (1.0 + float(sc["torque_gain_error"]))) - 1.0
            # the sensor's model: sigma^2 (exponentially weighted over the window) x c
            lam = cfg.residual_forgetting(rate)
            s_res = lfilter([1.0], [1.0, -lam], e * e)[last]
            n_res = lfilter([1.0], [1.0, -lam], use.astype(float))[last]
            stds = {"sensor (sigma^2 c)": m_hat * np.sqrt(s_res / n_res * cfg.correlation_samples(rate) * p1[last])}
            window = phi[max(0, last - int(round(cfg.window_s * rate)) + 1): last + 1]
            offset = m_hat * delta * window.sum() / (window * window).sum()
            for b in BLOCKS_S:
                lrv = batch_means_lrv(e[: last + 1][use[: last + 1]], max(1, int(round(b * rate))), cfg.window_s / b)
                stat = m_hat * np.sqrt(lrv * p1[last])
                stds[f"batch means {b:g} s"] = stat
                stds[f"batch means {b:g} s + offset"] = float(np.hypot(stat, offset))
            rows.append((err, stds))
        errs = np.array([r[0] for r in rows])
        out[str(rate)] = {"gain_removed_mean_pct": float(100 * errs.mean()),
                          "gain_removed_std_pct": float(100 * errs.std()),
                          "models": {name: {"mean_rel_std_pct": float(100 * np.mean([r[1][name] for r in rows])),
                                            "inside_2std": float(np.mean([abs(r[0]) <= 2 * r[1][name]
                                                                          for r in rows]))}
                                     for name in rows[0][1]}}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=40, help="drives with the ECU torque errors")
    ap.add_argument("--n-exact", type=int, default=20, help="drives with an exact ECU torque")
    ap.add_argument("--seed", type=int, default=5150)
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "rls_std_rate.json")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    veh = VehicleParams.from_dict(yaml.safe_load((ROOT / "conf" / "vehicle" / "truck.yaml").read_text()))
    cfg = RlsSensorConfig()
    rng = np.random.default_rng(args.seed)
    sets = {}
    for name, n, effects in (("ecu_torque_errors", args.n, Effects()),
                             ("exact_torque", args.n_exact, Effects(ecu_torque_error=False))):
        masses = np.round(rng.uniform(7050.0, 12450.0, n), 0)
        logs = []
        for i, m in enumerate(masses):
            df, sc = random_pedal_logs(veh, [float(m)], 600.0, seed=args.seed + 7 * i + len(sets), effects=effects,
                                       speed_band_kph=(62.0, 92.0), hold_s=(1.5, 11.0))[0]
            logs.append((df.drop(columns=[c for c in df.columns if c.startswith("true_")]), sc))
        sets[name] = run_set(logs, veh, cfg)
    for name, by_rate in sets.items():
        for rate, r in by_rate.items():
            cells = ", ".join(f"{k} {v['mean_rel_std_pct']:.2f} % / {v['inside_2std']:.2f}" for k, v in r["models"].items()
                              if "0.5" in k or "sensor" in k)
            print(f"{name} {rate:>3} Hz: error (g removed) {r['gain_removed_mean_pct']:+.2f} ± "
                  f"{r['gain_removed_std_pct']:.2f} %; std / inside ±2 std: {cells}")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({"seed": args.seed, "offset_prior_mps2": cfg.offset_prior(veh), "sets": sets,
                                     "wall_s": round(time.perf_counter() - t0, 1)}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
