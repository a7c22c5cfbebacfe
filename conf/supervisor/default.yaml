# The LSTM supervisor (thesis 4.2) and the supervised RLS (figure 4.1).
# Thesis schedule: Adam 0.002, -1 % every 100 epochs, batch 160 (full batch), 500 epochs at 100 Hz on an
# A100. Here: 10 Hz (anti-aliased), mini-batches of 16, Adam 0.005, 150 epochs, to fit 2 CPU cores.
rate_hz: 10
n_jobs: 2                   # variants trained side by side (processes, one torch thread each)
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
  patience_epochs: null     # no early stopping: with Adam 0.005 on batches of 16 the validation loss is noisy,
                            # and a patience of 30 stopped multi_mass at epoch 73 in a noisy phase (README)
  seed: 0
  n_threads: 1
  progress: false           # a line every 10 epochs instead of a bar (variants train side by side)
target_precision: 0.97      # the decision threshold is the lowest reaching this on validation
start_mass_kg: 9500         # supervised estimate before the first reliable sample
average_reliable_s: 60      # supervised estimate = mean RLS mass over the last 60 s of reliable samples (half the
                            # RLS window); 0: the latest reliable RLS estimate, thesis figure 4.1 (README)
unseen_dataset: supervisor_unseen
wltc_dataset: truck_test
variants:
  thesis:                   # thesis 4.2: inputs incl. the RLS mass, trained on 12 t only
    train_dataset: supervisor
    inputs: [speed_mps, engine_speed_rpm, engine_torque_nm, accel_mps2, mass_hat_kg]
  multi_mass:               # the same inputs, trained across 7-13 t (no 8/10/14 t)
    train_dataset: supervisor_multi
    inputs: [speed_mps, engine_speed_rpm, engine_torque_nm, accel_mps2, mass_hat_kg]
  mass_free:                # no mass input: excitation and the RLS estimate's rate of change instead
    train_dataset: supervisor
    inputs: [speed_mps, engine_speed_rpm, engine_torque_nm, accel_mps2, excitation_db, mass_hat_rate_pct_per_s]
  gain_free:                # beyond the thesis: label = the RLS on the torque without the run's ECU gain error and
    train_dataset: supervisor_multi   # offset within 3 %, i.e. "the excitation sufficed"; the mass_free inputs,
    label: label_gain_free            # across 7-13 t. The thesis label is mostly set by that gain error (README)
    inputs: [speed_mps, engine_speed_rpm, engine_torque_nm, accel_mps2, excitation_db, mass_hat_rate_pct_per_s]
