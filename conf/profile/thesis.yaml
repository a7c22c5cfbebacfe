# @package _global_
# The thesis's data sizes (chapters 4-5), exact counts. The default profile.
profile: thesis
datasets:
  supervisor:            # thesis 4.3: 8 runs x 3000 s at 100 Hz, 7 t truck + 5 t load
    kind: supervisor
    vehicle: truck
    sample_rate_hz: 100
    n_runs: 8
    duration_s: 3000
    mass_kg: 12000
    gear: 8
    speed_band_kph: [60, 95]
    chunk_scenarios: 8
  supervisor_unseen:     # the supervisor on masses it never saw (thesis 4.3 trains on 12 t only)
    kind: supervisor
    vehicle: truck
    sample_rate_hz: 100
    n_runs: 2
    duration_s: 3000
    mass_kg: [8000, 10000, 14000]
    gear: 8
    speed_band_kph: [60, 95]
    chunk_scenarios: 8
  supervisor_multi:      # the same amount of data as `supervisor`, over masses it does not test on
    kind: supervisor
    vehicle: truck
    sample_rate_hz: 100
    n_runs: 1
    duration_s: 3000
    mass_kg: [7000, 7500, 9000, 9500, 11000, 11500, 12500, 13000]
    gear: 8
    speed_band_kph: [60, 95]
    chunk_scenarios: 8
  # Thesis 5.2: R_i = [6.8, 6.8 + i] t, 9 masses x 4 speeds x 2 initial x 11 final pedals x 5 ramps = 3960 runs
  # of 10 s. Here 6 initial x 6 final pedals (6480 runs, the same 1/8 for validation): with the thesis's
  # initial pedals of 0 or 100 % every training window opens at a pedal end stop, the networks key on it, and
  # on the WLTC windows (which open at 36-67 %) N1 put every load near 7.8 t: T1-T4 max error 14.6 %
  # (README, "Learned mass estimators"). The thesis grid: datasets.estimator.initial_pedals_pct=[0,100]
  # datasets.estimator.final_pedals_pct=[0,10,20,30,40,50,60,70,80,90,100] datasets.estimator.n_validation=495
  estimator:
    kind: estimator
    vehicle: truck
    sample_rate_hz: 100
    mass_min_kg: 6800
    ranges_t: [1, 2, 3, 4]
    n_masses: 9
    initial_speeds_kph: [60, 70, 80, 90]
    initial_pedals_pct: [0, 20, 40, 60, 80, 100]
    final_pedals_pct: [0, 20, 40, 60, 80, 100]
    ramp_times_s: [0.5, 1, 2, 5, 10]
    duration_s: 10
    n_validation: 810    # 5670 training / 810 validation (thesis: 3465 / 495)
    gear: 8
    chunk_scenarios: 500
  truck_test:            # thesis 5.2 / 4.4: WLTC class 2 cut at the top speed
    kind: truck_test
    vehicle: truck
    sample_rate_hz: 100
    mass_min_kg: 6800
    load_max_kg: 4000
    load_step_kg: 200
    whole_cycle_mass_kg: 12000
    cycle_start_s: 0
    window_start_s: 1520   # T1-T6: 6 x 10 s from here (thesis 5.2)
    window_length_s: 60
    segment_s: 10
    chunk_scenarios: 22
  bus_train:             # thesis 5.4, table 5.2: 9 masses x 5 winds x 9 grades = 405 runs at 20 Hz
    kind: bus
    vehicle: city_bus
    sample_rate_hz: 20
    masses_kg: [14000, 14500, 15000, 15500, 16000, 16500, 17000, 17500, 18000]
    winds_kph: [0, 10, 20, 30, 40]
    grades_pct: [0, 2, -2, 4, -4, 6, -6, 8, -8]
    cruise_speeds_kph: [20, 30, 50]
    grade_layout: constant
    cruise_s: [5, 17]
    accel_mps2: [0.6, 1.2]
    decel_mps2: 1.0
    dwell_s: 3
    n_validation_fraction: 0.1111111111111111   # one ninth (thesis 5.5)
    chunk_scenarios: 405
  bus_test:              # table 5.2 testing: 8 masses x 3 winds, grades 0/+-5 % within each run
    kind: bus
    vehicle: city_bus
    sample_rate_hz: 20
    masses_kg: [14250, 14750, 15250, 15750, 16250, 16750, 17250, 17750]
    winds_kph: [12, 24, 36]
    grades_pct: [0, 5, -5]
    cruise_speeds_kph: [25, 45, 35]
    grade_layout: profile
    cruise_s: [5, 17]
    accel_mps2: [0.6, 1.2]
    decel_mps2: 1.0
    dwell_s: 3
    n_validation_fraction: 0
    chunk_scenarios: 24
