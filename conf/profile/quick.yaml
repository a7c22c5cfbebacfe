# @package _global_
# A first look: the thesis's datasets thinned out so the pipeline runs in a few minutes.
profile: quick
datasets:
  supervisor:            # thesis 4.3: 8 runs x 3000 s at 100 Hz, 7 t truck + 5 t load
    kind: supervisor
    vehicle: truck
    sample_rate_hz: 100
    n_runs: 4
    duration_s: 900
    mass_kg: 12000
    gear: 8
    speed_band_kph: [60, 95]
    chunk_scenarios: 4
  supervisor_unseen:     # the supervisor on masses it never saw (thesis 4.3 trains on 12 t only)
    kind: supervisor
    vehicle: truck
    sample_rate_hz: 100
    n_runs: 1
    duration_s: 900
    mass_kg: [8000, 10000, 14000]
    gear: 8
    speed_band_kph: [60, 95]
    chunk_scenarios: 8
  supervisor_multi:      # the same amount of data as `supervisor`, over masses it does not test on
    kind: supervisor
    vehicle: truck
    sample_rate_hz: 100
    n_runs: 1
    duration_s: 900
    mass_kg: [7000, 7500, 9000, 9500, 11000, 11500, 12500, 13000]
    gear: 8
    speed_band_kph: [60, 95]
    chunk_scenarios: 8
  estimator:             # thesis 5.2: R_i = [6.8, 6.8 + i] t, 9 x 4 x 2 x 11 x 5 = 3960 runs of 10 s
    kind: estimator
    vehicle: truck
    sample_rate_hz: 100
    mass_min_kg: 6800
    ranges_t: [1, 2, 3, 4]
    n_masses: 5
    initial_speeds_kph: [60, 70, 80, 90]
    initial_pedals_pct: [0, 50, 100]   # not only the end stops (thesis profile, conf/profile/thesis.yaml)
    final_pedals_pct: [0, 20, 40, 60, 80, 100]
    ramp_times_s: [0.5, 2, 10]
    duration_s: 10
    n_validation: 135    # 1/8, as in the thesis
    gear: 8
    chunk_scenarios: 500
  truck_test:            # thesis 5.2 / 4.4: WLTC class 2 cut at the top speed
    kind: truck_test
    vehicle: truck
    sample_rate_hz: 100
    mass_min_kg: 6800
    load_max_kg: 4000
    load_step_kg: 500
    whole_cycle_mass_kg: 12000
    cycle_start_s: 1474  # a standstill before the T1-T6 window
    window_start_s: 1520   # T1-T6: 6 x 10 s from here (thesis 5.2)
    window_length_s: 60
    segment_s: 10
    chunk_scenarios: 10
  bus_train:             # thesis 5.4, table 5.2: 9 masses x 5 winds x 9 grades = 405 runs at 20 Hz
    kind: bus
    vehicle: city_bus
    sample_rate_hz: 20
    masses_kg: [14000, 15000, 16000, 17000, 18000]
    winds_kph: [0, 20, 40]
    grades_pct: [0, 4, -4, 8, -8]
    cruise_speeds_kph: [20, 30, 50]
    grade_layout: constant
    cruise_s: [5, 17]
    accel_mps2: [0.6, 1.2]
    decel_mps2: 1.0
    dwell_s: 3
    n_validation_fraction: 0.1111111111111111   # one ninth (thesis 5.5)
    chunk_scenarios: 75
  bus_test:              # table 5.2 testing: 8 masses x 3 winds, grades 0/+-5 % within each run
    kind: bus
    vehicle: city_bus
    sample_rate_hz: 20
    masses_kg: [14250, 15750, 17250]
    winds_kph: [12, 24, 36]
    grades_pct: [0, 5, -5]
    cruise_speeds_kph: [25, 45, 35]
    grade_layout: profile
    cruise_s: [5, 17]
    accel_mps2: [0.6, 1.2]
    decel_mps2: 1.0
    dwell_s: 3
    n_validation_fraction: 0
    chunk_scenarios: 9
supervisor:
  train:
    max_epochs: 40
train_estimator:         # a first look: a fraction of the thesis profile's epochs
  calibration: {n_logs: 400}
  truck: {max_epochs: 40, patience_epochs: 15}
  bus: {max_epochs: 40, patience_epochs: 15}
