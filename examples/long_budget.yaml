# A budget of one's own for `surfclass reproduce --budget examples/long_budget.yaml`:
# the `fast` tuning (4 x 4 and 6 x 4 trials x epochs), then training for up to 150 epochs with an early
# stop after 20 without improvement, on one window every 0.4 s drawn from a fresh phase each epoch.
name: long
base: fast
epochs: 150
early_stopping: 20
resample_train: true
