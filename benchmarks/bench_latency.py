"""Latency of the virtual load sensor: per-sample streaming updates and the batch call over a one-hour log.

Pinned to one core (``sched_setaffinity``), one torch / ONNX Runtime thread.
Measures, in microseconds per sample (mean over many calls, after warm-up):

* ``RlsStream.update`` for every RLS variant (regressors, selection, RLS,
  uncertainty: the whole sample), target <= 10 us, on samples with their
  time stamp too (``_timed``: the stream checks each step), with the pooled fit
  (``RlsSensorConfig.update = "pooled"``) on top of the sliding window, and
  with the slip correction (``RlsSensorConfig.slip_correction``);
* one step of a 2 x 16 LSTM (the thesis estimator) at batch 1: the compiled
  NumPy-weights step, ONNX Runtime on the exported step graph, and
  ``nn.LSTM`` stepped one sample at a time for reference; target <= 30 us;
* ``LearnedStream.update`` and ``SupervisedRlsStream.update`` per sample;

and, in seconds, the batch call (``check_log`` + trace) over a one-hour
100 Hz log from the simulator for each method, target <= 5 s (RLS), plus
the CLI end to end on that log as Parquet.

Networks have the thesis sizes with random weights (timing does not depend
on the weights). Writes ``benchmarks/results/latency.json``.

    python benchmarks/bench_latency.py [--hours 1.0]
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import io
import json
import os
import platform
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import numpy as np  # noqa: E402
import torch  # noqa: E402
import yaml  # noqa: E402

from hdvmass.estimation.regressors import RegressorConfig  # noqa: E402
from hdvmass.learning.checkpoint import Checkpoint  # noqa: E402
from hdvmass.learning.models import ESTIMATOR_NET, SUPERVISOR_NET, EstimatorNet, SupervisorNet  # noqa: E402
from hdvmass.learning.normalise import MinMaxNormaliser  # noqa: E402
from hdvmass.physics.vehicle import VehicleParams  # noqa: E402
from hdvmass.sensor.batch import (SUPERVISED_RLS, LearnedSettings, SupervisorSettings, learned_trace,  # noqa: E402
                                  rls_required, rls_trace, supervised_trace)
from hdvmass.sensor.config import RlsSensorConfig  # noqa: E402
from hdvmass.sensor.log_check import check_log  # noqa: E402
from hdvmass.sensor.recurrent_step import RecurrentStep  # noqa: E402
from hdvmass.sensor.simlogs import random_pedal_logs  # noqa: E402
from hdvmass.dataprep.derived import source_columns  # noqa: E402
from hdvmass.sensor.streaming import LearnedStream, RlsStream, SupervisedRlsStream  # noqa: E402
from machine import cpu_model  # noqa: E402  (benchmarks/machine.py, beside this script)

# the pipeline's truck inputs (conf/config.yaml preprocess.truck.features): the slope of the speed is derived
EST_FEATURES = ("speed_mps", "accel_from_speed_mps2", "engine_torque_nm", "engine_speed_rpm", "pedal_pct")
SUP_FEATURES = ("speed_mps", "engine_speed_rpm", "engine_torque_nm", "accel_mps2", "mass_hat_kg")


def _per_call_us(fn, args_list, repeat: int = 3, reset=None) -> float:
    """Best of ``repeat`` passes over ``args_list``: mean microseconds per call; ``reset`` (untimed) before
    each pass, for samples whose time stamps must not go back between passes.

    The garbage collector is off while a pass runs, as in :mod:`timeit`: the
    benchmark holds a whole log as Python objects, and a full collection over
    them, triggered by whichever estimator happens to be timed, cost that one
    up to 2x.
    """
    best = float("inf")
    enabled = gc.isenabled()
    try:
        for _ in range(repeat):
            if reset is not None:
                reset()
            gc.collect()
            gc.disable()
            t0 = time.perf_counter()
            for a in args_list:
                fn(a)
            best = min(best, (time.perf_counter() - t0) / len(args_list))
            if enabled:
                gc.enable()
    finally:
        if enabled:
            gc.enable()
    return best * 1e6


def _nets():
    torch.manual_seed(0)
    est = EstimatorNet(ESTIMATOR_NET).eval()
    xn = MinMaxNormaliser(np.array([15, -1, -200, 600, 0.0]), np.array([27, 1, 1000, 2000, 100.0]), EST_FEATURES)
    yn = MinMaxNormaliser(np.array([6800.0]), np.array([10800.0]), ("mass_kg",))
    # a std model as train_estimator writes it (values of the same size as N4's): the sensor evaluates it
    # at the end of every window
    std_model = {"s0": 0.009, "kappa_mps2": 0.001, "scale": 1.06, "coverage": 0.95, "k_std": 2.0, "n_fit": 190,
                 "n_conformal": 190, "accel_min_mps2": 0.05}
    # the shape of the configured truck networks: 10 s windows at 5 Hz (preprocess.truck)
    est_ck = Checkpoint(est, "estimator", "truck", EST_FEATURES, xn, yn,
                        {"metrics": {"n_steps": 50, "rate_hz": 5.0, "val_mape_pct": 2.0, "std_model": std_model}})
    sup = SupervisorNet(SUPERVISOR_NET).eval()
    sn = MinMaxNormaliser(np.array([15, 600, -200, -1, 5000.0]), np.array([27, 2000, 1000, 1, 15000.0]), SUP_FEATURES)
    sup_ck = Checkpoint(sup, "supervisor", "truck", SUP_FEATURES, sn, None, {"rate_hz": 10.0, "threshold": 0.5})
    return est_ck, sup_ck


def _mass_free_supervisor() -> Checkpoint:
    """A supervisor of the thesis size on the inputs of the gain_free and mass_free variants."""
    torch.manual_seed(1)
    feats = ("speed_mps", "engine_speed_rpm", "engine_torque_nm", "accel_mps2", "excitation_db",
             "mass_hat_rate_pct_per_s")
    sup = SupervisorNet(replace(SUPERVISOR_NET, n_inputs=len(feats))).eval()
    sn = MinMaxNormaliser(np.array([15, 600, -200, -1, 50.0, 0.0]), np.array([27, 2000, 1000, 1, 120.0, 5.0]), feats)
    return Checkpoint(sup, "supervisor", "truck", feats, sn, None, {"rate_hz": 10.0, "threshold": 0.5})


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0, help="length of the batch log")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "latency.json")
    args = ap.parse_args(argv)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    torch.set_num_threads(1)
    veh = VehicleParams.from_dict(yaml.safe_load((ROOT / "conf" / "vehicle" / "truck.yaml").read_text()))
    t0 = time.perf_counter()
    df, _ = random_pedal_logs(veh, [9400.0], duration_s=3600.0 * args.hours, seed=3)[0]
    sim_s = time.perf_counter() - t0
    df = df.drop(columns=[c for c in df.columns if c.startswith("true_")])
    est_ck, sup_ck = _nets()
    res: dict = {"machine": {"python": platform.python_version(), "torch": torch.__version__,
                             "cpu": cpu_model(), "cores_used": 1},
                 "log": {"hours": args.hours, "rate_hz": 100.0, "samples": len(df), "simulate_s": round(sim_s, 2)},
                 "stream_us_per_sample": {}, "lstm_step_us": {}, "batch_s": {}}

    # --- streaming RLS: the whole per-sample update, dict sample in ---------------------------------------
    cfg0 = RlsSensorConfig()
    log = check_log(df, veh, rls_required(cfg0) + ["accel_mps2", "pedal_pct"])
    cols = list(log.signals)
    rows = [dict(zip(cols, v)) for v in zip(*[log.signals[c][:60000] for c in cols])]
    for variant in ("sliding_window", "constant_forgetting", "exponential_resetting", "vahidi"):
        s = RlsStream(veh, 100.0, RlsSensorConfig(variant=variant))
        for r in rows[:2000]:
            s.update(r)  # compile and warm up
        s.reset()
        res["stream_us_per_sample"][f"rls_{variant}"] = round(_per_call_us(s.update, rows[:50000]), 2)
    # samples that carry their time stamp: the stream checks each step (hdvmass.sensor.sample_clock)
    stamped = [{**r, "t_s": float(t)} for r, t in zip(rows, log.t_s)]
    s = RlsStream(veh, 100.0, RlsSensorConfig())
    for r in stamped[:2000]:
        s.update(r)
    s.reset()
    res["stream_us_per_sample"]["rls_sliding_window_timed"] = round(_per_call_us(s.update, stamped[:50000],
                                                                                  reset=s.reset), 2)
    # the pooled fit over the selection (RlsSensorConfig.update "pooled", the CLI's --update pooled)
    pooled_cfg = RlsSensorConfig(update="pooled", regressors=RegressorConfig(exclude_pedal_released=True))
    s = RlsStream(veh, 100.0, pooled_cfg, ("clutch_engaged", "brake_pct", "grade_rad", "pedal_pct"))
    for r in rows[:2000]:
        s.update(r)
    s.reset()
    res["stream_us_per_sample"]["rls_sliding_window_pooled"] = round(_per_call_us(s.update, rows[:50000]), 2)
    # the supervised RLS's RLS: the thesis selection, y less the pooled fit's constant term (SUPERVISED_RLS)
    s = RlsStream(veh, 100.0, SUPERVISED_RLS, ("clutch_engaged", "brake_pct", "grade_rad", "pedal_pct"))
    for r in rows[:2000]:
        s.update(r)
    s.reset()
    res["stream_us_per_sample"]["rls_sliding_window_offset"] = round(_per_call_us(s.update, rows[:50000]), 2)
    # --slip-correction: an uncorrected RLS beside the reported one models the slip (rls_kernel.slip_step)
    for key, c in (("rls_sliding_window_slip_correction", RlsSensorConfig(slip_correction=True)),
                   ("rls_sliding_window_offset_slip_correction", replace(SUPERVISED_RLS, slip_correction=True))):
        s = RlsStream(veh, 100.0, c, ("clutch_engaged", "brake_pct", "grade_rad", "pedal_pct"))
        for r in rows[:2000]:
            s.update(r)
        s.reset()
        res["stream_us_per_sample"][key] = round(_per_call_us(s.update, rows[:50000]), 2)
    sup_stream = SupervisedRlsStream(veh, 100.0, sup_ck, SupervisorSettings(10.0, 0.5), cfg0)
    for r in rows[:2000]:
        sup_stream.update(r)
    sup_stream.reset()
    res["stream_us_per_sample"]["supervised_rls_100hz"] = round(_per_call_us(sup_stream.update, rows[:30000], 2), 2)
    # with the offset correction (SUPERVISED_RLS, the CLI's default): a second, uncorrected RLS feeds the supervisor
    sup_off = SupervisedRlsStream(veh, 100.0, sup_ck, SupervisorSettings(10.0, 0.5), SUPERVISED_RLS)
    for r in rows[:2000]:
        sup_off.update(r)
    sup_off.reset()
    res["stream_us_per_sample"]["supervised_rls_100hz_offset"] = round(_per_call_us(sup_off.update, rows[:30000], 2), 2)
    sup_off.reset()
    res["stream_us_per_sample"]["supervised_rls_100hz_offset_timed"] = round(
        _per_call_us(sup_off.update, stamped[:30000], 2, reset=sup_off.reset), 2)
    sup_slip = SupervisedRlsStream(veh, 100.0, sup_ck, SupervisorSettings(10.0, 0.5),
                                   replace(SUPERVISED_RLS, slip_correction=True))
    for r in rows[:2000]:
        sup_slip.update(r)
    sup_slip.reset()
    res["stream_us_per_sample"]["supervised_rls_100hz_offset_slip_correction"] = round(
        _per_call_us(sup_slip.update, rows[:30000], 2), 2)
    # the gain_free / mass_free supervisors' inputs: the window's excitation and the RLS mass's rate of change
    free_ck = _mass_free_supervisor()
    for key, c in (("supervised_rls_100hz_offset_mass_free_inputs", SUPERVISED_RLS),
                   ("supervised_rls_100hz_offset_slip_correction_mass_free_inputs",
                    replace(SUPERVISED_RLS, slip_correction=True))):
        st = SupervisedRlsStream(veh, 100.0, free_ck, SupervisorSettings(10.0, 0.5), c)
        for r in rows[:2000]:
            st.update(r)
        st.reset()
        res["stream_us_per_sample"][key] = round(_per_call_us(st.update, rows[:30000], 2), 2)
    # every sample flagged (threshold 0), so every used sample updates: the latest estimate against the
    # 60 s mean of reliable time (a running sum over a 6000-sample queue)
    for key, average_s in (("supervised_rls_100hz_all_reliable_latest", 0.0),
                           ("supervised_rls_100hz_all_reliable_average_60s", 60.0)):
        st = SupervisedRlsStream(veh, 100.0, sup_ck, SupervisorSettings(10.0, 0.0, average_s=average_s), cfg0)
        for r in rows[:2000]:
            st.update(r)
        st.reset()
        res["stream_us_per_sample"][key] = round(_per_call_us(st.update, rows[:30000], 2), 2)
    rows5 = rows[::20]  # the 100 Hz log at the network's 5 Hz
    for policy in ("onset", "rolling"):
        ls = LearnedStream(veh, est_ck, LearnedSettings.from_checkpoint(est_ck, window_start=policy))
        for r in rows5[:500]:
            ls.update(r)
        ls.reset()
        res["stream_us_per_sample"][f"lstm_stream_{policy}_5hz"] = round(_per_call_us(ls.update, rows5[:5000]), 2)
        # the 100 Hz samples themselves, averaged in blocks of 20 to the network's 5 Hz: per 100 Hz sample
        ls = LearnedStream(veh, est_ck, LearnedSettings.from_checkpoint(est_ck, window_start=policy), rate_hz=100.0)
        for r in rows[:2000]:
            ls.update(r)
        ls.reset()
        res["stream_us_per_sample"][f"lstm_stream_{policy}_100hz_blocks"] = round(
            _per_call_us(ls.update, rows[:30000], reset=ls.reset), 2)

    # --- one LSTM step at batch 1 -----------------------------------------------------------------------
    rs = RecurrentStep.from_module(est_ck.model)
    st = rs.zero_state(1)
    xs = [np.random.default_rng(i).normal(size=(1, 5)) for i in range(20000)]
    rs.step(xs[0], st)
    res["lstm_step_us"]["numpy_weights_compiled_step"] = round(_per_call_us(lambda x: rs.step(x, st), xs), 2)
    try:
        import onnxruntime as ort

        from hdvmass.sensor.onnx_export import onnx_step_model

        so = ort.SessionOptions()
        so.intra_op_num_threads = 1
        so.inter_op_num_threads = 1
        sess = ort.InferenceSession(onnx_step_model(est_ck).SerializeToString(), so,
                                    providers=["CPUExecutionProvider"])
        h = np.zeros((2, 1, 16), np.float32)
        feeds = [{"x": x.astype(np.float32), "h_in": h, "c_in": h} for x in xs[:10000]]
        for f in feeds[:200]:
            sess.run(None, f)
        res["lstm_step_us"]["onnxruntime_step"] = round(_per_call_us(lambda f: sess.run(None, f), feeds), 2)
    except ImportError:
        res["lstm_step_us"]["onnxruntime_step"] = None
    body = est_ck.model.body

    def torch_step(x, state={"s1": None, "s2": None}):
        with torch.no_grad():
            h1, state["s1"] = body.layer1(x, state["s1"])
            h2, state["s2"] = body.upper(body.norm1(h1), state["s2"])
            return est_ck.model.head(h2[:, -1])

    xt = [torch.from_numpy(x.astype(np.float32))[:, None, :] for x in xs[:3000]]
    for x in xt[:100]:
        torch_step(x)
    res["lstm_step_us"]["torch_nn_lstm_step"] = round(_per_call_us(torch_step, xt, 2), 2)

    # --- batch over the whole log ---------------------------------------------------------------------
    def timed(fn):
        t = time.perf_counter()
        fn()
        return round(time.perf_counter() - t, 3)

    res["batch_s"]["rls_check_and_trace"] = timed(
        lambda: rls_trace(check_log(df, veh, rls_required(cfg0)), veh, cfg0))
    for variant in ("constant_forgetting", "exponential_resetting", "vahidi"):
        c = RlsSensorConfig(variant=variant)
        res["batch_s"][f"rls_{variant}"] = timed(lambda: rls_trace(check_log(df, veh, rls_required(c)), veh, c))
    res["batch_s"]["rls_pooled"] = timed(
        lambda: rls_trace(check_log(df, veh, rls_required(pooled_cfg)), veh, pooled_cfg))
    res["batch_s"]["supervised_rls"] = timed(lambda: supervised_trace(
        check_log(df, veh, rls_required(cfg0) + ["accel_mps2"]), veh, sup_ck, SupervisorSettings(10.0, 0.5), cfg0))
    res["batch_s"]["supervised_rls_offset"] = timed(lambda: supervised_trace(
        check_log(df, veh, rls_required(SUPERVISED_RLS) + ["accel_mps2"]), veh, sup_ck,
        SupervisorSettings(10.0, 0.5), SUPERVISED_RLS))
    # --slip-correction: the slip model needs the uncorrected RLS's mass, a second RLS pass
    slip_cfg = RlsSensorConfig(slip_correction=True)
    res["batch_s"]["rls_slip_correction"] = timed(
        lambda: rls_trace(check_log(df, veh, rls_required(slip_cfg)), veh, slip_cfg))
    slip_sup = replace(SUPERVISED_RLS, slip_correction=True)
    res["batch_s"]["supervised_rls_offset_slip_correction"] = timed(lambda: supervised_trace(
        check_log(df, veh, rls_required(slip_sup) + ["accel_mps2"]), veh, sup_ck,
        SupervisorSettings(10.0, 0.5), slip_sup))
    res["batch_s"]["supervised_rls_all_reliable_average_60s"] = timed(lambda: supervised_trace(
        check_log(df, veh, rls_required(cfg0) + ["accel_mps2"]), veh, sup_ck,
        SupervisorSettings(10.0, 0.0, average_s=60.0), cfg0))
    for policy in ("onset", "rolling"):
        res["batch_s"][f"lstm_{policy}"] = timed(lambda: learned_trace(
            check_log(df, veh, source_columns(EST_FEATURES) + ["gear"]), veh, est_ck,
            LearnedSettings.from_checkpoint(est_ck, window_start=policy)))
    from hdvmass.cli import main as cli_main

    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "hour.parquet"
        df.to_parquet(p, index=False)
        out = Path(tmp) / "est.parquet"
        argv_ = ["estimate", str(p), "--vehicle", "truck", "--method", "rls", "--out", str(out)]
        with contextlib.redirect_stdout(io.StringIO()):
            res["batch_s"]["cli_rls_parquet_end_to_end"] = timed(lambda: cli_main(argv_))
    res["targets"] = {"rls_update_us": 10, "lstm_step_us": 30, "batch_rls_one_hour_s": 5}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(res, indent=1) + "\n")
    print(json.dumps({k: res[k] for k in ("stream_us_per_sample", "lstm_step_us", "batch_s")}, indent=1))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
