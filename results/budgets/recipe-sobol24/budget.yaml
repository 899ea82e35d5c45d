# The recipe budget with a longer stage 2: 24 trials per set (instead of 6), every study starting from
# its own scrambled Sobol design (seeded by the study's name), then TPE. Stage 1 and the trainings are
# those of `recipe` (4-member cross-fitted ensembles, the accuracy monitor, weight averaging).
#   surfclass reproduce borealtc --budget results/budgets/recipe-sobol24/budget.yaml --models cnn --seeds 3
name: recipe_sobol24
base: recipe
params_trials: 24
tuning_design: sobol
