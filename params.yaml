# Composed from conf/ by `hdvmass compose-params`; edit conf/, not this file.
vehicles:
  truck:
    name: truck
    kind: truck
    body:
      mass_unladen_kg: 7000.0
      mass_max_kg: 12000.0
      drag_coef: 0.55
      frontal_area_m2: 8.5
      air_density_kgpm3: 1.225
      top_speed_kph: 95.0
      pitch_rad_per_mps2: 0.003
    engine:
      idle_speed_rpm: 600.0
      max_speed_rpm: 2500.0
      full_load_speed_rpm:
      - 600.0
      - 800.0
      - 1000.0
      - 1200.0
      - 1750.0
      - 2000.0
      - 2300.0
      - 2500.0
      full_load_torque_nm:
      - 450.0
      - 650.0
      - 850.0
      - 1000.0
      - 1000.0
      - 870.0
      - 764.0
      - 0.0
      drag_speed_rpm:
      - 600.0
      - 1000.0
      - 1500.0
      - 2000.0
      - 2500.0
      drag_torque_nm:
      - 70.0
      - 90.0
      - 120.0
      - 150.0
      - 185.0
      inertia_kgm2: 0.8
      torque_lag_s: 0.25
      reference_torque_nm: 1000.0
    driveline:
      gear_ratios:
      - 9.0
      - 6.574
      - 4.802
      - 3.508
      - 2.562
      - 1.872
      - 1.367
      - 1.0
      gear_efficiencies:
      - 0.96
      - 0.96
      - 0.96
      - 0.96
      - 0.96
      - 0.96
      - 0.96
      - 0.98
      final_drive_ratio: 3.2
      final_drive_efficiency: 0.96
      spin_loss_torque_nm: 5.0
      spin_loss_torque_per_radps: 0.02
      inertia_transmission_kgm2: 0.9
      inertia_driveshaft_kgm2: 0.15
      inertia_wheels_kgm2: 80.0
      torsional_stiffness_nm_per_rad: 120000.0
      torsional_damping_nms_per_rad: 1500.0
      shift_time_s: 0.8
      shift_reversal_dwell_s: 2.0
      upshift_speed_rpm:
      - 1150.0
      - 1400.0
      downshift_speed_rpm:
      - 700.0
      - 850.0
      launch_speed_rpm: 900.0
    tyres:
      wheel_radius_m: 0.506
      rolling_coef: 0.00738
      rolling_coef_slope_per_mps: 0.0001476
      rolling_ref_speed_mps: 22.22
      slip_stiffness: 10.0
      driven_axle_load_share: 0.65
    brakes:
      max_decel_mps2: 6.0
      retarder_max_force_n: 12000.0
      retarder_full_speed_mps: 15.0
    sensors:
      speed_mps:
        noise_std: 0.02
        bias_std: 0.0
        quantum: 0.00108507
        delay_s: 0.0
      accel_mps2:
        noise_std: 0.03
        bias_std: 0.02
        quantum: 0.001
        delay_s: 0.0
      engine_torque_nm:
        noise_std: 2.0
        bias_std: 10.0
        quantum: 10.0
        delay_s: 0.05
      engine_speed_rpm:
        noise_std: 0.5
        bias_std: 0.0
        quantum: 0.125
        delay_s: 0.0
      pedal_pct:
        noise_std: 0.0
        bias_std: 0.0
        quantum: 0.4
        delay_s: 0.0
      grade_rad:
        noise_std: 0.001
        bias_std: 0.0
        quantum: 0.0
        delay_s: 0.0
      elevation_m:
        noise_std: 0.3
        bias_std: 0.0
        quantum: 0.0
        delay_s: 0.0
      torque_gain_error_std: 0.02
    sources:
      body:
        mass_unladen_kg: 'thesis 4.3: ''a truck ... which has 7 tons of unladen mass'''
        mass_max_kg: '12 t: upper mass of vehicle category N2 (EU Regulation 2018/858,
          Annex I); the thesis''s 12 t supervisor truck'
        drag_coef: '0.55: upper end of the Cd 0.47-0.55 of the ICCT/carculator truck
          models (rigid box body, no side skirts)'
        frontal_area_m2: '8.5 m2: 2.55 m legal width (EU Directive 96/53/EC) x ~3.55
          m body height, less the gap under the chassis (engineering estimate)'
        air_density_kgpm3: '1.225 kg/m3: ISO 2533 standard atmosphere at sea level,
          15 C; the thesis assumes constant density (4.3)'
        top_speed_kph: '95 km/h: the thesis drives the truck up to 95 kph (4.3, 5.2);
          cutting WLTC class 2 at 95 km/h puts the T1-T6 window where thesis 5.2 describes
          it (EU limiters are set at 90 km/h, Directive 92/6/EEC, a limit the thesis
          truck exceeds)'
        pitch_rad_per_mps2: '0.17 deg per m/s2 of acceleration: engineering estimate
          of body squat on leaf/air suspension; couples gravity into the accelerometer'
      engine:
        idle_speed_rpm: '600 rpm: typical idle of 6-7 l Euro VI truck diesels (engineering
          estimate)'
        max_speed_rpm: '2500 rpm: governor cut-off above the 2300 rpm rated speed
          (engineering estimate)'
        full_load_speed_rpm: breakpoints of the full-load curve, same as full_load_torque_nm
        full_load_torque_nm: '1000 N m plateau 1200-1750 rpm and 184 kW (764 N m)
          at 2300 rpm: the published rating of 6.9 l medium-duty diesels such as the
          MAN D0836 LFL (250 PS); low-speed fall-off is an engineering estimate'
        drag_speed_rpm: breakpoints of the motoring curve, same as drag_torque_nm
        drag_torque_nm: motoring torque = fmep * V_d / (4 pi) with V_d = 6.9 l and
          fmep 1.3-3.4 bar rising with speed, within the friction+pumping range for
          diesels in Heywood (1988), Internal Combustion Engine Fundamentals, ch.
          13
        inertia_kgm2: '0.8 kg m2: crankshaft, flywheel and clutch of a 6-7 l diesel
          (engineering estimate)'
        torque_lag_s: 0.25 s first-order torque build-up (turbo lag) of a turbocharged
          diesel at mid speed (engineering estimate)
        reference_torque_nm: SAE J1939-71 SPN 544 'Engine Reference Torque', the scale
          of the percent torque signal; set to the peak torque
      driveline:
        gear_ratios: geometric series from 9.0 to 1.0 (direct-drive top gear), the
          spread of 8-speed medium-duty truck gearboxes (design choice)
        gear_efficiencies: 'two gear meshes at ~98 % each (0.96) in the indirect gears,
          direct drive 0.98: Naunheimer et al. (2011), Automotive Transmissions, 2nd
          ed., ch. 3'
        final_drive_ratio: '3.2: puts the engine at ~1510 rpm at 90 km/h in direct
          top gear, on the torque plateau (design choice)'
        final_drive_efficiency: '0.96 for a hypoid final drive: Naunheimer et al.
          (2011), ch. 3'
        spin_loss_torque_nm: load-independent churning/bearing drag at gearbox input,
          ~1 kW at cruise (engineering estimate)
        spin_loss_torque_per_radps: speed-proportional part of the churning drag (engineering
          estimate)
        inertia_transmission_kgm2: 'J_t of thesis eq. 3.39: engine 0.8 + clutch and
          gearbox input 0.1 kg m2 (engineering estimate)'
        inertia_driveshaft_kgm2: 'J_d of thesis eq. 3.39: propeller shaft and gearbox
          output (engineering estimate)'
        inertia_wheels_kgm2: 'J_w of thesis eq. 3.39: six 22.5 in wheels with 295/80R22.5
          tyres at ~13 kg m2 each, plus the axle (engineering estimate)'
        torsional_stiffness_nm_per_rad: half-shaft and propeller-shaft stiffness at
          the wheels (engineering estimate); with the inertias above it puts the shuffle
          mode at 2.2-2.4 Hz in 1st gear and 16.8 Hz in 8th (7-12 t)
        torsional_damping_nms_per_rad: engineering estimate; gives a damping ratio
          of 0.09 for the 1st-gear shuffle mode (lightly damped, the low-gear shuffle
          a driver feels) and 0.66 in 8th
        shift_time_s: 0.8 s torque interruption of an automated manual gearbox shift
          (engineering estimate)
        shift_reversal_dwell_s: '2 s during which no shift reverses the last one (unless
          the engine falls below idle): the anti-hunting lockout of automated manual
          gearbox shift schedules, which keep a second or more between opposite shifts
          (engineering estimate); without it a driver who floors the pedal in the
          torque gap of an upshift shifts straight back'
        upshift_speed_rpm: economy-oriented AMT shift map (early upshifts onto the
          torque plateau), by pedal; puts the truck in top gear above ~60 km/h as
          in the thesis (design choice)
        downshift_speed_rpm: downshift points by pedal (design choice)
        launch_speed_rpm: engine speed held while the clutch slips at launch (engineering
          estimate)
      tyres:
        wheel_radius_m: '0.506 m: FASTSim Class 8 truck vehicle files (NREL)'
        rolling_coef: 'Wong (2008), Theory of Ground Vehicles, 4th ed., sec. 1.2:
          radial truck tyres f_r = 0.0041 + 0.000041 V[km/h], evaluated at the 80
          km/h reference'
        rolling_coef_slope_per_mps: 'Wong (2008) sec. 1.2: 0.000041 per km/h = 0.0001476
          per m/s'
        rolling_ref_speed_mps: '80 km/h, the middle of the thesis''s 60-95 km/h band:
          the speed at which the nominal coefficient holds'
        slip_stiffness: longitudinal slip stiffness of ~10 (force per load per unit
          slip) for truck tyres on dry asphalt (engineering estimate after Pacejka
          (2012), Tire and Vehicle Dynamics)
        driven_axle_load_share: 65 % of the weight on the driven rear axle of a loaded
          4x2 rigid truck (engineering estimate)
      brakes:
        max_decel_mps2: 'service brake: UNECE Regulation No. 13 requires >= 5 m/s2
          for N-category vehicles; 6 m/s2 at full pedal and maximum mass'
        retarder_max_force_n: '12 kN at the wheels, ~1 m/s2 at 12 t: a driveline retarder/exhaust
          brake as a secondary brake (engineering estimate)'
        retarder_full_speed_mps: retarder force rises linearly up to 54 km/h (hydrodynamic
          retarders lose force at low speed; engineering estimate)
      sensors:
        speed_mps: SAE J1939-71 SPN 84 wheel-based vehicle speed, 1/256 km/h per bit
          = 0.001085 m/s; 0.02 m/s jitter of the tooth-wheel sensor (engineering estimate)
        accel_mps2: 'MEMS accelerometer: 0.03 m/s2 noise, 0.02 m/s2 run-to-run bias
          (engineering estimate for automotive-grade IMUs)'
        engine_torque_nm: SAE J1939-71 SPN 513 'Actual Engine - Percent Torque', 1
          % of reference torque per bit (10 N m); EEC1 sent every 10 ms, 50 ms total
          latency and 10 N m offset spread (engineering estimate)
        engine_speed_rpm: SAE J1939-71 SPN 190 engine speed, 0.125 rpm per bit; 0.5
          rpm crank-sensor jitter (engineering estimate)
        pedal_pct: SAE J1939-71 SPN 91 accelerator pedal position, 0.4 % per bit
        grade_rad: map/inclinometer grade with 0.001 rad noise (engineering estimate)
        elevation_m: map/GNSS elevation with 0.3 m noise (engineering estimate)
        torque_gain_error_std: ECU torque estimates are a model of fuelling, typically
          within a few percent of the dynamometer torque; 2 % standard deviation per
          run (engineering estimate; the accuracy floor it implies is reported with
          every figure)
  city_bus:
    name: city_bus
    kind: bus
    body:
      mass_unladen_kg: 12000.0
      mass_max_kg: 19500.0
      drag_coef: 0.65
      frontal_area_m2: 7.6
      air_density_kgpm3: 1.225
      top_speed_kph: 80.0
      pitch_rad_per_mps2: 0.003
    engine:
      idle_speed_rpm: 650.0
      max_speed_rpm: 2400.0
      full_load_speed_rpm:
      - 650.0
      - 900.0
      - 1100.0
      - 1200.0
      - 1600.0
      - 1900.0
      - 2200.0
      - 2400.0
      full_load_torque_nm:
      - 600.0
      - 900.0
      - 1150.0
      - 1200.0
      - 1200.0
      - 1100.0
      - 955.0
      - 0.0
      drag_speed_rpm:
      - 650.0
      - 1000.0
      - 1500.0
      - 2000.0
      - 2400.0
      drag_torque_nm:
      - 80.0
      - 100.0
      - 135.0
      - 170.0
      - 205.0
      inertia_kgm2: 1.0
      torque_lag_s: 0.3
      reference_torque_nm: 1200.0
    driveline:
      gear_ratios:
      - 3.49
      - 1.86
      - 1.41
      - 1.0
      - 0.75
      gear_efficiencies:
      - 0.94
      - 0.95
      - 0.95
      - 0.97
      - 0.95
      final_drive_ratio: 6.2
      final_drive_efficiency: 0.96
      spin_loss_torque_nm: 8.0
      spin_loss_torque_per_radps: 0.03
      inertia_transmission_kgm2: 1.2
      inertia_driveshaft_kgm2: 0.15
      inertia_wheels_kgm2: 70.0
      torsional_stiffness_nm_per_rad: 150000.0
      torsional_damping_nms_per_rad: 2000.0
      shift_time_s: 0.5
      shift_reversal_dwell_s: 2.0
      upshift_speed_rpm:
      - 1300.0
      - 2000.0
      downshift_speed_rpm:
      - 800.0
      - 1100.0
      launch_speed_rpm: 1000.0
    tyres:
      wheel_radius_m: 0.47
      rolling_coef: 0.00646
      rolling_coef_slope_per_mps: 0.0001476
      rolling_ref_speed_mps: 16.0
      slip_stiffness: 10.0
      driven_axle_load_share: 0.65
    brakes:
      max_decel_mps2: 6.0
      retarder_max_force_n: 15000.0
      retarder_full_speed_mps: 10.0
    sensors:
      speed_mps:
        noise_std: 0.02
        bias_std: 0.0
        quantum: 0.00108507
        delay_s: 0.0
      accel_mps2:
        noise_std: 0.03
        bias_std: 0.02
        quantum: 0.001
        delay_s: 0.0
      engine_torque_nm:
        noise_std: 2.0
        bias_std: 12.0
        quantum: 12.0
        delay_s: 0.05
      engine_speed_rpm:
        noise_std: 0.5
        bias_std: 0.0
        quantum: 0.125
        delay_s: 0.0
      pedal_pct:
        noise_std: 0.0
        bias_std: 0.0
        quantum: 0.4
        delay_s: 0.0
      grade_rad:
        noise_std: 0.001
        bias_std: 0.0
        quantum: 0.0
        delay_s: 0.0
      elevation_m:
        noise_std: 0.3
        bias_std: 0.0
        quantum: 0.0
        delay_s: 0.0
      torque_gain_error_std: 0.02
    sources:
      body:
        mass_unladen_kg: 12 t kerb mass of a 12 m diesel city bus (e.g. Mercedes-Benz
          Citaro, manufacturer data ~11.5-12.5 t)
        mass_max_kg: '19.5 t: maximum authorised mass of a two-axle bus, EU Directive
          96/53/EC as amended by (EU) 2015/719'
        drag_coef: '0.65: blunt bus front, within the 0.6-0.8 range reported for city
          buses (Hucho (1998), Aerodynamics of Road Vehicles)'
        frontal_area_m2: 2.55 m width x ~3.0 m height (EU Directive 96/53/EC width
          limit; engineering estimate of height)
        air_density_kgpm3: '1.225 kg/m3: ISO 2533 standard atmosphere at sea level,
          15 C'
        top_speed_kph: 80 km/h governed top speed of city buses (engineering estimate;
          the thesis's bus cycles stay below 50 km/h)
        pitch_rad_per_mps2: '0.17 deg per m/s2 of acceleration: body squat/dive on
          air suspension (engineering estimate)'
      engine:
        idle_speed_rpm: 650 rpm idle of 7-9 l bus diesels (engineering estimate)
        max_speed_rpm: 2400 rpm governor cut-off (engineering estimate)
        full_load_speed_rpm: breakpoints of the full-load curve, same as full_load_torque_nm
        full_load_torque_nm: '1200 N m at 1200-1600 rpm and 220 kW at 2200 rpm: the
          rating class of 7.7 l city-bus diesels such as the Mercedes-Benz OM 936
          h (manufacturer data); low-speed fall-off is an engineering estimate'
        drag_speed_rpm: breakpoints of the motoring curve, same as drag_torque_nm
        drag_torque_nm: motoring torque = fmep * V_d / (4 pi) with V_d = 7.7 l and
          fmep 1.3-3.3 bar, after Heywood (1988), Internal Combustion Engine Fundamentals,
          ch. 13
        inertia_kgm2: 1.0 kg m2 crankshaft and flywheel of a 7-9 l diesel (engineering
          estimate)
        torque_lag_s: 0.3 s torque build-up of a turbocharged diesel (engineering
          estimate)
        reference_torque_nm: SAE J1939-71 SPN 544 'Engine Reference Torque', set to
          the peak torque
      driveline:
        gear_ratios: first five ratios of the Allison 3000-series close-ratio automatic
          (3.49/1.86/1.41/1.00/0.75; manufacturer data), its 6th gear dropped for
          the thesis's 5-gear bus
        gear_efficiencies: planetary automatic with locked converter, 94-97 % (engineering
          estimate after Naunheimer et al. (2011), Automotive Transmissions)
        final_drive_ratio: '6.2: city-bus rear axles run 5.7-6.5; puts the engine
          at ~1300 rpm at 50 km/h in 5th (design choice)'
        final_drive_efficiency: '0.96 hypoid final drive: Naunheimer et al. (2011),
          ch. 3'
        spin_loss_torque_nm: load-independent pump and churning drag of an automatic
          (engineering estimate)
        spin_loss_torque_per_radps: speed-proportional part of the drag (engineering
          estimate)
        inertia_transmission_kgm2: 'J_t of thesis eq. 3.39: engine, flywheel and gearbox
          input (engineering estimate)'
        inertia_driveshaft_kgm2: 'J_d of thesis eq. 3.39: propeller shaft and gearbox
          output (engineering estimate)'
        inertia_wheels_kgm2: 'J_w of thesis eq. 3.39: six 22.5 in wheels with 275/70R22.5
          tyres (engineering estimate)'
        torsional_stiffness_nm_per_rad: half-shaft and propeller-shaft stiffness at
          the wheels (engineering estimate); with the inertias above it puts the shuffle
          mode at 2.8 Hz in 1st gear and 11 Hz in 5th (14-18 t)
        torsional_damping_nms_per_rad: engineering estimate; gives a damping ratio
          of 0.12 for the 1st-gear shuffle mode and 0.46 in 5th
        shift_time_s: 0.5 s torque dip of an automatic shift (engineering estimate;
          the converter is modelled as locked)
        shift_reversal_dwell_s: '2 s during which no shift reverses the last one (unless
          the engine falls below idle): the anti-hunting lockout of automatic shift
          schedules, which keep a second or more between opposite shifts (engineering
          estimate); without it a driver who floors the pedal in the torque gap of
          an upshift shifts straight back'
        upshift_speed_rpm: upshift points of the shift map, by pedal (design choice)
        downshift_speed_rpm: downshift points by pedal (design choice)
        launch_speed_rpm: converter stall-like engine speed during launch (engineering
          estimate)
      tyres:
        wheel_radius_m: '0.47 m dynamic rolling radius of 275/70R22.5 bus tyres (ETRTO
          dimensions: 957 mm diameter)'
        rolling_coef: 'Wong (2008), Theory of Ground Vehicles, sec. 1.2: radial truck
          tyres f_r = 0.0041 + 0.000041 V[km/h], at the 57.6 km/h reference'
        rolling_coef_slope_per_mps: 'Wong (2008) sec. 1.2: 0.000041 per km/h = 0.0001476
          per m/s'
        rolling_ref_speed_mps: '57.6 km/h: reference speed of the nominal coefficient,
          above the bus cycles'' cruise speeds (design choice)'
        slip_stiffness: longitudinal slip stiffness ~10 for truck/bus tyres (engineering
          estimate after Pacejka (2012), Tire and Vehicle Dynamics)
        driven_axle_load_share: 65 % of the weight on the driven rear axle of a two-axle
          city bus (engineering estimate)
      brakes:
        max_decel_mps2: UNECE Regulation No. 13 requires >= 5 m/s2 for M3 buses; 6
          m/s2 at full pedal and maximum mass
        retarder_max_force_n: '15 kN at the wheels: integrated hydrodynamic retarder
          of a city-bus automatic (engineering estimate)'
        retarder_full_speed_mps: retarder force rises linearly up to 36 km/h (engineering
          estimate)
      sensors:
        speed_mps: SAE J1939-71 SPN 84, 1/256 km/h per bit; 0.02 m/s tooth-wheel jitter
          (engineering estimate)
        accel_mps2: 'MEMS accelerometer: 0.03 m/s2 noise, 0.02 m/s2 run-to-run bias
          (engineering estimate)'
        engine_torque_nm: SAE J1939-71 SPN 513, 1 % of reference torque per bit (12
          N m); 50 ms latency (engineering estimate)
        engine_speed_rpm: SAE J1939-71 SPN 190, 0.125 rpm per bit; 0.5 rpm jitter
          (engineering estimate)
        pedal_pct: SAE J1939-71 SPN 91, 0.4 % per bit
        grade_rad: map/inclinometer grade with 0.001 rad noise (engineering estimate)
        elevation_m: map/GNSS elevation with 0.3 m noise (engineering estimate)
        torque_gain_error_std: 2 % standard deviation of the ECU torque estimate's
          gain, per run (engineering estimate)
effects:
  engine_maps: true
  torque_lag: true
  ecu_torque_error: true
  engine_torque_spread: false
  driveline_losses: true
  driveline_compliance: true
  clutch_shifts: true
  tyre_slip: true
  speed_dependent_rolling: true
  wind: true
  grade: true
  sensor_noise: true
  sensor_bias: true
  sensor_quantisation: true
  sensor_delay: true
  accel_gravity_coupling: true
supervisor:
  rate_hz: 10
  n_jobs: 2
  net:
    cell: lstm
    hidden_units: 8
    n_layers: 2
    dropout: 0.2
    layer_norm: true
    n_inputs: 5
  train:
    optimiser: adam
    lr_initial: 0.005
    lr_drop_factor: 0.99
    lr_drop_period_epochs: 100
    grad_clip_norm: null
    batch_size: 16
    max_epochs: 150
    patience_epochs: null
    seed: 0
    n_threads: 1
    progress: false
  target_precision: 0.97
  start_mass_kg: 9500
  average_reliable_s: 60
  unseen_dataset: supervisor_unseen
  wltc_dataset: truck_test
  variants:
    thesis:
      train_dataset: supervisor
      inputs:
      - speed_mps
      - engine_speed_rpm
      - engine_torque_nm
      - accel_mps2
      - mass_hat_kg
    multi_mass:
      train_dataset: supervisor_multi
      inputs:
      - speed_mps
      - engine_speed_rpm
      - engine_torque_nm
      - accel_mps2
      - mass_hat_kg
    mass_free:
      train_dataset: supervisor
      inputs:
      - speed_mps
      - engine_speed_rpm
      - engine_torque_nm
      - accel_mps2
      - excitation_db
      - mass_hat_rate_pct_per_s
    gain_free:
      train_dataset: supervisor_multi
      label: label_gain_free
      inputs:
      - speed_mps
      - engine_speed_rpm
      - engine_torque_nm
      - accel_mps2
      - excitation_db
      - mass_hat_rate_pct_per_s
train_estimator:
  seed: 20240614
  n_jobs: 2
  n_threads: 1
  networks: null
  experiment: estimator
  progress: false
  calibration:
    n_logs: 1200
    duration_s: 20
    coverage: 0.95
    k_std: 2
  truck:
    cell: lstm
    hidden_units: 16
    n_layers: 2
    dropout: 0.5
    layer_norm: true
    sequence_s: 10
    rate_hz: 5
    input_scaling: standard
    optimiser: adam
    lr_initial: 0.0025
    lr_drop_factor: 1.0
    lr_drop_period_epochs: 100
    grad_clip_norm: 1.0
    grad_clip_mode: per_parameter
    l2_regularisation: 0.0
    momentum: 0.9
    batch_size: 64
    max_epochs: 130
    patience_epochs: 40
    ema_decay: null
  bus:
    cell: lstm
    hidden_units: 15
    n_layers: 2
    dropout: 0.5
    layer_norm: true
    sequence_s: 20
    rate_hz: 10
    input_scaling: standard
    optimiser: adam
    lr_initial: 0.004
    lr_drop_factor: 0.95
    lr_drop_period_epochs: 4
    grad_clip_norm: 1.0
    grad_clip_mode: per_parameter
    l2_regularisation: 0.0
    momentum: 0.9
    batch_size: 64
    max_epochs: 150
    patience_epochs: 40
    ema_decay: null
profile: thesis
datasets:
  supervisor:
    kind: supervisor
    vehicle: truck
    sample_rate_hz: 100
    n_runs: 8
    duration_s: 3000
    mass_kg: 12000
    gear: 8
    speed_band_kph:
    - 60
    - 95
    chunk_scenarios: 8
  supervisor_unseen:
    kind: supervisor
    vehicle: truck
    sample_rate_hz: 100
    n_runs: 2
    duration_s: 3000
    mass_kg:
    - 8000
    - 10000
    - 14000
    gear: 8
    speed_band_kph:
    - 60
    - 95
    chunk_scenarios: 8
  supervisor_multi:
    kind: supervisor
    vehicle: truck
    sample_rate_hz: 100
    n_runs: 1
    duration_s: 3000
    mass_kg:
    - 7000
    - 7500
    - 9000
    - 9500
    - 11000
    - 11500
    - 12500
    - 13000
    gear: 8
    speed_band_kph:
    - 60
    - 95
    chunk_scenarios: 8
  estimator:
    kind: estimator
    vehicle: truck
    sample_rate_hz: 100
    mass_min_kg: 6800
    ranges_t:
    - 1
    - 2
    - 3
    - 4
    n_masses: 9
    initial_speeds_kph:
    - 60
    - 70
    - 80
    - 90
    initial_pedals_pct:
    - 0
    - 20
    - 40
    - 60
    - 80
    - 100
    final_pedals_pct:
    - 0
    - 20
    - 40
    - 60
    - 80
    - 100
    ramp_times_s:
    - 0.5
    - 1
    - 2
    - 5
    - 10
    duration_s: 10
    n_validation: 810
    gear: 8
    chunk_scenarios: 500
  truck_test:
    kind: truck_test
    vehicle: truck
    sample_rate_hz: 100
    mass_min_kg: 6800
    load_max_kg: 4000
    load_step_kg: 200
    whole_cycle_mass_kg: 12000
    cycle_start_s: 0
    window_start_s: 1520
    window_length_s: 60
    segment_s: 10
    chunk_scenarios: 22
  bus_train:
    kind: bus
    vehicle: city_bus
    sample_rate_hz: 20
    masses_kg:
    - 14000
    - 14500
    - 15000
    - 15500
    - 16000
    - 16500
    - 17000
    - 17500
    - 18000
    winds_kph:
    - 0
    - 10
    - 20
    - 30
    - 40
    grades_pct:
    - 0
    - 2
    - -2
    - 4
    - -4
    - 6
    - -6
    - 8
    - -8
    cruise_speeds_kph:
    - 20
    - 30
    - 50
    grade_layout: constant
    cruise_s:
    - 5
    - 17
    accel_mps2:
    - 0.6
    - 1.2
    decel_mps2: 1.0
    dwell_s: 3
    n_validation_fraction: 0.1111111111111111
    chunk_scenarios: 405
  bus_test:
    kind: bus
    vehicle: city_bus
    sample_rate_hz: 20
    masses_kg:
    - 14250
    - 14750
    - 15250
    - 15750
    - 16250
    - 16750
    - 17250
    - 17750
    winds_kph:
    - 12
    - 24
    - 36
    grades_pct:
    - 0
    - 5
    - -5
    cruise_speeds_kph:
    - 25
    - 45
    - 35
    grade_layout: profile
    cruise_s:
    - 5
    - 17
    accel_mps2:
    - 0.6
    - 1.2
    decel_mps2: 1.0
    dwell_s: 3
    n_validation_fraction: 0
    chunk_scenarios: 24
seed: 20240614
sim:
  dt_s: 0.01
  n_jobs: 2
preprocess:
  criteria:
    gear: 8
    speed_band_kph:
    - 60
    - 95
    clutch_engaged: true
    no_braking: true
    pedal_applied: true
  truck:
    rate_hz: 5
    sequence_s: 10
    features:
    - speed_mps
    - accel_from_speed_mps2
    - engine_torque_nm
    - engine_speed_rpm
    - pedal_pct
    derived_window_s: 0.4
  bus:
    rate_hz: 10
    sequence_s: 20
    features:
    - engine_torque_nm
    - engine_speed_rpm
    - accel_mps2
    - speed_mps
    - brake_pct
    - elevation_m
    - wind_mps
    derived_window_s: 0.4
rls:
  variant: sliding_window
  window_s: 120
  regularisation: 1000000.0
  theta0_per_kg: 0.0001
  forgetting: 0.9999
  forgetting_grade: 0.999
  regressors:
    accel_source: speed
    derivative_window_s: 0.51
    derivative_polyorder: 3
    driveline_efficiency: true
    use_wind: false
    torque_latency_s: null
    speed_dependent_rolling: true
  reliable_threshold_pct: 3.0
  label_datasets:
  - supervisor
  - supervisor_multi
  - supervisor_unseen
  test_only_datasets:
  - supervisor_unseen
  supervisor_sequence_s: 120
  split:
  - 0.8
  - 0.1
  - 0.1
  report_times_s:
  - 30
  - 60
  - 120
  - 300
  - 600
  - 1200
  - 2400
