# @package _global_
# For tests: every dataset, tiny, so the whole pipeline runs in seconds.
profile: smoke
datasets:
  supervisor:            # thesis 4.3: 8 runs x 3000 s at 100 Hz, 7 t truck + 5 t load
    kind: supervisor
    vehicle: truck
    sample_rate_hz: 100
    n_runs: 2
    duration_s: 600
    mass_kg: 12000
    gear: 8
    speed_band_kph: [60, 95]
    chunk_scenarios: 2
  supervisor_unseen:     # the supervisor on masses it never saw (thesis 4.3 trains on 12 t only)
    kind: supervisor
    vehicle: truck
    sample_rate_hz: 100
    n_runs: 1
    duration_s: 300
    mass_kg: [10000]
    gear: 8
    speed_band_kph: [60, 95]
    chunk_scenarios: 8
  supervisor_multi:      # the same amount of data as `supervisor`, over masses it does not test on
    kind: supervisor
    vehicle: truck
    sample_rate_hz: 100
    n_runs: 1
    duration_s: 600
    mass_kg: [7500, 11500]
    gear: 8
    speed_band_kph: [60, 95]
    chunk_scenarios: 8
  estimator:             # thesis 5.2: R_i = [6.8, 6.8 + i] t, 9 x 4 x 2 x 11 x 5 = 3960 runs of 10 s
    kind: estimator
    vehicle: truck
    sample_rate_hz: 100
    mass_min_kg: 6800
    ranges_t: [1, 2, 3, 4]
    n_masses: 3
    initial_speeds_kph: [60, 80]
    initial_pedals_pct: [0, 100]
    final_pedals_pct: [0, 50, 100]
    ramp_times_s: [1, 5]
    duration_s: 10
    n_validation: 9
    gear: 8
    chunk_scenarios: 1000
  truck_test:            # thesis 5.2 / 4.4: WLTC class 2 cut at the top speed
    kind: truck_test
    vehicle: truck
    sample_rate_hz: 100
    mass_min_kg: 6800
    load_max_kg: 4000
    load_step_kg: 2000
    whole_cycle_mass_kg: 12000
    cycle_start_s: 1474  # a standstill before the T1-T6 window
    window_start_s: 1520   # T1-T6: 6 x 10 s from here (thesis 5.2)
    window_length_s: 60
    segment_s: 10
    chunk_scenarios: 4
  bus_train:             # thesis 5.4, table 5.2: 9 masses x 5 winds x 9 grades = 405 runs at 20 Hz
    kind: bus
    vehicle: city_bus
    sample_rate_hz: 20
    masses_kg: [14000, 18000]
    winds_kph: [0, 40]
    grades_pct: [0, 8]
    cruise_speeds_kph: [20, 30, 50]
    grade_layout: constant
    cruise_s: [5, 17]
    accel_mps2: [0.6, 1.2]
    decel_mps2: 1.0
    dwell_s: 3
    n_validation_fraction: 0.25
    chunk_scenarios: 8
  bus_test:              # table 5.2 testing: 8 masses x 3 winds, grades 0/+-5 % within each run
    kind: bus
    vehicle: city_bus
    sample_rate_hz: 20
    masses_kg: [15250]
    winds_kph: [24]
    grades_pct: [0, 5, -5]
    cruise_speeds_kph: [25, 45, 35]
    grade_layout: profile
    cruise_s: [5, 17]
    accel_mps2: [0.6, 1.2]
    decel_mps2: 1.0
    dwell_s: 3
    n_validation_fraction: 0
    chunk_scenarios: 1
supervisor:
  train:
    max_epochs: 3
    patience_epochs: null
rls:
  split: [0.6, 0.2, 0.2]  # 10 windows of 2 min: 6 / 2 / 2
train_estimator:         # seconds: checks that the stage runs end to end, not a trained network
  calibration: {n_logs: 200}
  truck: {max_epochs: 2, patience_epochs: null}
  bus: {max_epochs: 2, patience_epochs: null}
