# The learned mass estimators (thesis chapter 5): N1-N4, one per truck mass range R_i = [6.8, 6.8 + i] t
# (5.3), and the bus (5.5). Network and optimiser follow table 5.1; the schedule is this machine's (below).
#
# Thesis schedule: MATLAB, full batch, 5000 epochs (truck) / 20000 epochs (bus) at 100 Hz / 20 Hz on an A100,
# no early stopping, best-validation weights kept. Here: 5 Hz truck and 10 Hz bus windows (anti-aliased in
# preprocess), mini-batches, at most max_epochs with early stopping after patience_epochs without a better
# validation loss, best-validation weights kept, two networks side by side on 1 torch thread each (DESIGN
# section 8). See README "Learned estimators".
seed: ${seed}
n_jobs: 2               # networks trained side by side (processes)
n_threads: 1            # torch threads per process: 2 x 1 thread beat 1 x 2 threads here (DESIGN section 8)
networks: null          # null: every network of the profile (N<i> per datasets.estimator.ranges_t, and bus)
experiment: estimator   # MLflow experiment of the stage's runs
progress: false         # tqdm bar per epoch (off: two processes would interleave bars)
calibration:            # the truck networks' window std (hdvmass.sensor.calibrate), after training: mass +- k_std
  n_logs: 1200          # std holds `coverage` of the reliable windows of simulated 20 s pedal ramps the network
  duration_s: 20        # never saw, every value drawn over the training catalogue's ranges and the masses over
  coverage: 0.95        # the network's; null: std = sqrt(pi / 2) x validation MAPE (the bus always)
  k_std: 2
truck:                  # N1-N4: table 5.1
  cell: lstm            # lstm | gru
  hidden_units: 16      # cells per layer
  n_layers: 2
  dropout: 0.5
  layer_norm: true      # thesis 2.2.9 counts a layer norm after layer 1 (3286 for the bus net)
  sequence_s: ${preprocess.truck.sequence_s}   # must divide the prepared windows (re-windowed)
  rate_hz: ${preprocess.truck.rate_hz}         # must equal the prepared data's rate
  input_scaling: standard   # standard | minmax_symmetric | minmax, on the training data (README: [0, 1] stalled)
  optimiser: adam       # adam | rmsprop | sgd
  lr_initial: 0.0025
  lr_drop_factor: 1.0   # lr x factor every lr_drop_period_epochs (1.0: constant, as table 5.1)
  lr_drop_period_epochs: 100
  grad_clip_norm: 1.0   # table 5.1 "gradient threshold 1"
  grad_clip_mode: per_parameter   # MATLAB's l2norm: each parameter tensor on its own
  l2_regularisation: 0.0   # on weight matrices (MATLAB's default would be 1e-4)
  momentum: 0.9            # sgd only
  batch_size: 64        # thesis: full batch (3465); 89 updates per epoch (5670 windows) instead of 1
  max_epochs: 130       # thesis: 5000. At 5 Hz the best epochs of N1-N4 were 61-121 of 150 (README), so 130
  patience_epochs: 40   # keeps every one of them; thesis: no early stopping. 2-3 min per network, two side by side
  ema_decay: null       # per-step moving average of the weights, validated and kept (null: the raw weights, as the
                        # thesis); 0.998 averages about 6 epochs. Measured over seeds in README "Seeds": not the default
bus:                    # thesis 5.5: 2 x 15 LSTM; inputs preprocess.bus.features
  cell: lstm
  hidden_units: 15
  n_layers: 2
  dropout: 0.5
  layer_norm: true
  sequence_s: ${preprocess.bus.sequence_s}
  rate_hz: ${preprocess.bus.rate_hz}
  input_scaling: standard
  optimiser: adam
  lr_initial: 0.004      # table 5.3, the 15-cell row: 0.004, x 0.95 every 500 of the thesis's 20000 iterations,
  lr_drop_factor: 0.95   # i.e. 40 drops; here every 4 of 150 epochs (500 x 150 / 20000 = 3.75), 37 drops
  lr_drop_period_epochs: 4
  grad_clip_norm: 1.0
  grad_clip_mode: per_parameter
  l2_regularisation: 0.0
  momentum: 0.9
  batch_size: 64
  max_epochs: 150
  patience_epochs: 40
  ema_decay: null
