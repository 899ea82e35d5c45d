# The paper's stage-2 tuning (80 trials x 20 epochs per feature set) on the `fast` windows (one every
# 0.4 s, drawn from a fresh phase each epoch), then up to 150 epochs with an early stop after 20.
# Stage 1 stays at the fast 4 x 4. About 40 min per 100 Hz cell for the CNN on one CPU thread.
name: tuned80
base: fast
params_trials: 80
params_epochs: 20
epochs: 150
early_stopping: 20
resample_train: true
