# @package _global_
# LSTM against GRU at about equal size (table 5.3's LSTM 15, 3286 parameters; table 5.4's GRU 18, 3457),
# bus, 20 s, each with three training seeds: is the difference between the cells larger than the one
# between seeds of the same cell?
#   python -m hdvmass.sweep -m +sweep=cell_seeds
# then `hdvmass sweep-table --parent cell_seeds`.
defaults:
  - override /hydra/launcher: local   # joblib, 2 jobs (conf/hydra/launcher/local.yaml)

sweep:
  name: cell_seeds
  network: bus
  rows:
    - {sequence_s: 20, cell: lstm, hidden_units: 15, lr_initial: 0.004, lr_drop_factor: 0.95, drop_period_thesis_iterations: 500, thesis_train_error_pct: 3, thesis_val_error_pct: 2}
    - {sequence_s: 20, cell: gru, hidden_units: 18, lr_initial: 0.004, lr_drop_factor: 0.95, drop_period_thesis_iterations: 500, thesis_train_error_pct: 7, thesis_val_error_pct: 8}

hydra:
  sweeper:
    params:
      sweep.row: 0,1
      train_estimator.seed: 101,102,103
