# The pipeline. Stages read params.yaml (composed from conf/ by Hydra) and never conf/ itself.
# Each stage lists the package modules it imports (tests/test_dvc_yaml.py checks that the list covers
# them), so an edit reruns only the stages that run the edited code. The training stages raise glibc's mmap
# and trim thresholds: torch's allocations then stay in the heap, 1.3-1.4x faster here (DESIGN section 8).
stages:
  generate:
    cmd: python stages/generate.py --params params.yaml --out data/raw
    deps:
      - stages/generate.py
      - src/hdvmass/__init__.py
      - src/hdvmass/config.py
      - src/hdvmass/errors.py
      - src/hdvmass/physics
      - src/hdvmass/scenarios
      - src/hdvmass/io/__init__.py
      - src/hdvmass/io/atomic.py
      - src/hdvmass/io/generate.py
      - src/hdvmass/io/parquet.py
    params:
      - seed
      - sim
      - effects
      - vehicles
      - datasets
    outs:
      - data/raw
  preprocess:
    cmd: python stages/preprocess.py --params params.yaml --raw data/raw --out data/prepared
    deps:
      - stages/preprocess.py
      - data/raw
      - src/hdvmass/__init__.py
      - src/hdvmass/config.py
      - src/hdvmass/errors.py
      - src/hdvmass/physics
      - src/hdvmass/scenarios
      - src/hdvmass/dataprep
      - src/hdvmass/io/__init__.py
      - src/hdvmass/io/atomic.py
      - src/hdvmass/io/parquet.py
      - src/hdvmass/io/preprocess.py
    params:
      - seed
      - sim
      - effects
      - vehicles
      - datasets
      - preprocess
    outs:
      - data/prepared
  rls_label:
    cmd: >-
      python stages/rls_label.py --params params.yaml --prepared data/prepared
      --out data/labelled --metrics reports/rls_label.json
      --variants reports/rls_variants.md
    deps:
      - stages/rls_label.py
      - data/prepared/supervisor.parquet
      - data/prepared/supervisor_multi.parquet
      - data/prepared/supervisor_unseen.parquet
      - src/hdvmass/__init__.py
      - src/hdvmass/config.py
      - src/hdvmass/errors.py
      - src/hdvmass/physics
      - src/hdvmass/scenarios
      - src/hdvmass/dataprep
      - src/hdvmass/estimation
      - src/hdvmass/io/__init__.py
      - src/hdvmass/io/atomic.py
      - src/hdvmass/io/parquet.py
      - src/hdvmass/io/rls_label.py
    params:
      - seed
      - rls
    outs:
      - data/labelled
      - reports/rls_variants.md:
          cache: false
    metrics:
      - reports/rls_label.json:
          cache: false
  train_supervisor:
    cmd: >-
      env GLIBC_TUNABLES=glibc.malloc.mmap_threshold=4294967296:glibc.malloc.trim_threshold=17179869184 python stages/train_supervisor.py --params params.yaml --labelled data/labelled --raw data/raw
      --models models/supervisor --metrics reports/train_supervisor.json
    deps:
      - stages/train_supervisor.py
      - data/labelled
      - data/raw/truck_test.parquet
      - src/hdvmass/__init__.py
      - src/hdvmass/config.py
      - src/hdvmass/errors.py
      - src/hdvmass/physics
      - src/hdvmass/scenarios
      - src/hdvmass/dataprep
      - src/hdvmass/estimation
      - src/hdvmass/evaluation/__init__.py
      - src/hdvmass/evaluation/figures.py
      - src/hdvmass/io/__init__.py
      - src/hdvmass/io/atomic.py
      - src/hdvmass/io/parquet.py
      - src/hdvmass/io/preprocess.py
      - src/hdvmass/io/json_safe.py
      - src/hdvmass/io/tracking.py
      - src/hdvmass/io/supervisor_params.py
      - src/hdvmass/io/train_supervisor.py
      - src/hdvmass/learning/__init__.py
      - src/hdvmass/learning/checkpoint.py
      - src/hdvmass/learning/metrics.py
      - src/hdvmass/learning/models.py
      - src/hdvmass/learning/net_config.py
      - src/hdvmass/learning/normalise.py
      - src/hdvmass/learning/supervisor_data.py
      - src/hdvmass/learning/train.py
      - src/hdvmass/learning/train_config.py
    params:
      - supervisor
      - rls
      - preprocess.criteria
    outs:
      - models/supervisor
    metrics:
      - reports/train_supervisor.json:
          cache: false
  train_estimator:
    cmd: >-
      env GLIBC_TUNABLES=glibc.malloc.mmap_threshold=4294967296:glibc.malloc.trim_threshold=17179869184 python stages/train_estimator.py --params params.yaml --prepared data/prepared
      --models models/estimators --metrics reports/train_estimator.json
    deps:
      - stages/train_estimator.py
      - data/prepared
      - src/hdvmass/__init__.py
      - src/hdvmass/config.py
      - src/hdvmass/errors.py
      - src/hdvmass/physics
      - src/hdvmass/scenarios
      - src/hdvmass/dataprep
      - src/hdvmass/estimation
      - src/hdvmass/sensor
      - src/hdvmass/io/__init__.py
      - src/hdvmass/io/atomic.py
      - src/hdvmass/io/parquet.py
      - src/hdvmass/io/tracking.py
      - src/hdvmass/io/train_estimator.py
      - src/hdvmass/learning/__init__.py
      - src/hdvmass/learning/checkpoint.py
      - src/hdvmass/learning/estimator_config.py
      - src/hdvmass/learning/estimator_data.py
      - src/hdvmass/learning/estimator_eval.py
      - src/hdvmass/learning/metrics.py
      - src/hdvmass/learning/models.py
      - src/hdvmass/learning/net_config.py
      - src/hdvmass/learning/normalise.py
      - src/hdvmass/learning/train.py
      - src/hdvmass/learning/train_config.py
    params:
      - train_estimator
      - preprocess.truck
      - preprocess.bus
      - datasets.estimator.ranges_t
    outs:
      - models/estimators
    metrics:
      - reports/train_estimator.json:
          cache: false
  evaluate:
    cmd: >-
      python stages/evaluate.py --params params.yaml --labelled data/labelled --raw data/raw
      --prepared data/prepared --supervisor models/supervisor --estimators models/estimators --reports reports
    deps:
      - stages/evaluate.py
      - models/supervisor
      - models/estimators
      - data/labelled
      - data/raw/truck_test.parquet
      - data/prepared/truck_test.parquet
      - data/prepared/bus_train.parquet
      - data/prepared/bus_test.parquet
      - src/hdvmass/__init__.py
      - src/hdvmass/config.py
      - src/hdvmass/errors.py
      - src/hdvmass/physics
      - src/hdvmass/scenarios
      - src/hdvmass/dataprep
      - src/hdvmass/estimation
      - src/hdvmass/evaluation/__init__.py
      - src/hdvmass/evaluation/comparison.py
      - src/hdvmass/evaluation/estimator_figures.py
      - src/hdvmass/evaluation/figures.py
      - src/hdvmass/evaluation/thesis_values.py
      - src/hdvmass/evaluation/torque_floor.py
      - src/hdvmass/io/__init__.py
      - src/hdvmass/io/atomic.py
      - src/hdvmass/io/evaluate.py
      - src/hdvmass/io/json_safe.py
      - src/hdvmass/io/parquet.py
      - src/hdvmass/io/preprocess.py
      - src/hdvmass/io/supervisor_params.py
      - src/hdvmass/io/tracking.py
      - src/hdvmass/io/train_estimator.py
      - src/hdvmass/io/train_supervisor.py
      - src/hdvmass/learning
      - src/hdvmass/sensor
    params:
      - supervisor
      - rls
      - preprocess.criteria
    outs:
      - reports/figures:
          cache: false
      - reports/plots:
          cache: false
      - reports/thesis_comparison.md:
          cache: false
      - reports/evaluate_details.json:
          cache: false
    metrics:
      - reports/metrics.json:
          cache: false

# `dvc plots show` (offline: `--html-template` from `hdvmass plots-template`, see README)
plots:
  - supervisor_training:
      title: Supervisor (thesis variant), accuracy per epoch (cf. fig. 4.4)
      x: epoch
      y:
        reports/plots/training/supervisor_thesis.csv: [train_accuracy, val_accuracy]
  - estimator_validation_error:
      title: Estimators, validation error per epoch [%] (cf. fig. 5.10)
      x: epoch
      y:
        reports/plots/training/N1.csv: val_mape_pct
        reports/plots/training/N2.csv: val_mape_pct
        reports/plots/training/N3.csv: val_mape_pct
        reports/plots/training/N4.csv: val_mape_pct
        reports/plots/training/bus.csv: val_mape_pct
  - wltc_12t_error:
      title: WLTC class 2 at 12 t, mass error [%] of the RLS and the supervised RLS (cf. fig. 4.6)
      x: t_s
      y:
        reports/plots/wltc_12t.csv: [rls_err_pct, supervised_err_pct]
  - truck_test_T1:
      title: T1, estimate [t] against true mass [t] (cf. figs. 5.4-5.7)
      template: scatter
      x: true_mass_t
      y:
        reports/plots/truck_test/N1.csv: T1_t
        reports/plots/truck_test/N2.csv: T1_t
        reports/plots/truck_test/N3.csv: T1_t
        reports/plots/truck_test/N4.csv: [T1_t, truth_t]
  - truck_test_T2:
      title: T2, estimate [t] against true mass [t]
      template: scatter
      x: true_mass_t
      y:
        reports/plots/truck_test/N1.csv: T2_t
        reports/plots/truck_test/N2.csv: T2_t
        reports/plots/truck_test/N3.csv: T2_t
        reports/plots/truck_test/N4.csv: [T2_t, truth_t]
  - truck_test_T3:
      title: T3, estimate [t] against true mass [t]
      template: scatter
      x: true_mass_t
      y:
        reports/plots/truck_test/N1.csv: T3_t
        reports/plots/truck_test/N2.csv: T3_t
        reports/plots/truck_test/N3.csv: T3_t
        reports/plots/truck_test/N4.csv: [T3_t, truth_t]
  - truck_test_T4:
      title: T4, estimate [t] against true mass [t]
      template: scatter
      x: true_mass_t
      y:
        reports/plots/truck_test/N1.csv: T4_t
        reports/plots/truck_test/N2.csv: T4_t
        reports/plots/truck_test/N3.csv: T4_t
        reports/plots/truck_test/N4.csv: [T4_t, truth_t]
  - truck_test_T5:
      title: T5 (constant speed), estimate [t] against true mass [t]
      template: scatter
      x: true_mass_t
      y:
        reports/plots/truck_test/N1.csv: T5_t
        reports/plots/truck_test/N2.csv: T5_t
        reports/plots/truck_test/N3.csv: T5_t
        reports/plots/truck_test/N4.csv: [T5_t, truth_t]
  - truck_test_T6:
      title: T6 (deceleration), estimate [t] against true mass [t]
      template: scatter
      x: true_mass_t
      y:
        reports/plots/truck_test/N1.csv: T6_t
        reports/plots/truck_test/N2.csv: T6_t
        reports/plots/truck_test/N3.csv: T6_t
        reports/plots/truck_test/N4.csv: [T6_t, truth_t]
  - error_vs_load:
      title: Truck estimators, mean abs error in T1-T4 [%] against true mass [t]
      x: true_mass_t
      y:
        reports/plots/error_vs_load/N1.csv: t1_t4_mean_pct
        reports/plots/error_vs_load/N2.csv: t1_t4_mean_pct
        reports/plots/error_vs_load/N3.csv: t1_t4_mean_pct
        reports/plots/error_vs_load/N4.csv: t1_t4_mean_pct
  - bus_test:
      title: Bus test windows, estimate [t] against true mass [t] (cf. fig. 5.13)
      template: scatter
      x: true_mass_t
      y:
        reports/plots/bus_test.csv: estimate_t
