# Top of the configuration. `hdvmass compose-params` (and `dvc exp run`
# with hydra.enabled) composes this into params.yaml, which the stages read.
defaults:
  - vehicle@vehicles.truck: truck
  - vehicle@vehicles.city_bus: city_bus
  - effects: realistic
  - supervisor: default
  - train_estimator: default
  - profile: thesis
  - _self_

seed: 20240614
sim:
  dt_s: 0.01       # simulator step: 100 Hz, the thesis's sampling (4.1)
  n_jobs: 2        # datasets generated side by side (processes)

preprocess:
  criteria:          # thesis 4.3 / 5.2: clutch engaged, top gear, 60-95 km/h, no braking
    gear: 8
    speed_band_kph: [60, 95]
    clutch_engaged: true
    no_braking: true
    # Beyond the thesis: accelerator pressed. The retarder and exhaust brake act with the pedal released and
    # are not in brake_pct; inside the other criteria they biased the WLTC 12 t estimate by -11 %
    # (docs/wltc_rls_diagnosis.md). Rule-based RLS gating on engine torque or pedal is common (thesis ref. [10]).
    pedal_applied: true
  truck:             # inputs of the truck estimators N1-N4 (thesis 5.1), resampled (DESIGN §8)
    # 5 Hz (thesis: 100 Hz): 50 steps per 10 s window. oneDNN's LSTM costs more per step on longer sequences
    # here, and an epoch took 1.7x less time than at 10 Hz (README, "Learned mass estimators", which also
    # gives what it cost in accuracy); `preprocess.truck.rate_hz=10 train_estimator.truck.max_epochs=150`
    # restores the earlier networks.
    rate_hz: 5
    sequence_s: 10
    # Thesis 5.1: speed, acceleration, engine torque, engine speed, pedal. The acceleration here is the slope
    # of the wheel speed (hdvmass.dataprep.derived), not the accelerometer: its per-run bias (0.02 m/s2 std)
    # is 10 % of the 0.2 m/s2 of the T2 window, and with it N4's T1-T4 max error was 12.9 % (README,
    # "Learned mass estimators"). features: [..., accel_mps2, ...] restores the accelerometer.
    features: [speed_mps, accel_from_speed_mps2, engine_torque_nm, engine_speed_rpm, pedal_pct]
    derived_window_s: 0.4   # the causal slope's window: 3 samples at 5 Hz (0.2 s lag)
  bus:               # inputs of the bus estimator (thesis 5.5)
    rate_hz: 10
    sequence_s: 20
    # the accelerometer's a + g sin(grade) is the factor of the mass in the force balance on the bus's grades
    features: [engine_torque_nm, engine_speed_rpm, accel_mps2, speed_mps, brake_pct, elevation_m, wind_mps]
    derived_window_s: 0.4

rls:
  variant: sliding_window     # sliding_window | constant_forgetting | exponential_resetting | vahidi
  window_s: 120               # thesis 4.1: 2 min at 100 Hz
  regularisation: 1.0e6       # R of eq. 3.7, N^2
  theta0_per_kg: 1.0e-4       # theta_0 of eq. 3.7: a 10 t prior
  forgetting: 0.9999          # lambda of the forgetting/resetting variants (eqs. 3.22, 3.27)
  forgetting_grade: 0.999     # second factor of the mass + grade variant
  regressors:
    accel_source: speed       # speed | accelerometer (see hdvmass.estimation.regressors)
    derivative_window_s: 0.51
    derivative_polyorder: 3
    driveline_efficiency: true
    use_wind: false
    torque_latency_s: null    # the reported torque's latency, s; null: the vehicle file's (sensors.engine_torque_nm.delay_s)
    speed_dependent_rolling: true  # mu(v) of the vehicle's tyres instead of one coefficient
  reliable_threshold_pct: 3.0 # thesis 4.4: label 1 when |m_hat - m| / m <= 3 %
  label_datasets: [supervisor, supervisor_multi, supervisor_unseen]  # the first also gets the variant table
  test_only_datasets: [supervisor_unseen]
  supervisor_sequence_s: 120  # thesis 4.2: 2 min sequences, 200 instances
  split: [0.8, 0.1, 0.1]      # thesis 4.2: train / validation / test, balanced labels
  report_times_s: [30, 60, 120, 300, 600, 1200, 2400]
