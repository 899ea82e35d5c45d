# recipe_sobol24 whose deep final trainings draw fresh strided windows at every epoch (`resample_final`):
# its studies, window lengths and baseline cells are those of recipe_sobol24 (`tuning_from`), so only the
# final trainings are computed.
#   surfclass reproduce borealtc --budget results/budgets/recipe-sobol24-resampled/budget.yaml --models cnn --seeds 3
name: recipe_sobol24_resampled
base: recipe
params_trials: 24
tuning_design: sobol
tuning_from: recipe_sobol24
resample_final: true
