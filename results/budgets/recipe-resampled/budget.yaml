# The recipe budget whose deep final trainings draw fresh strided windows at every epoch (`resample_final`):
# its studies, window lengths and baseline cells are those of `fast` (`tuning_from`; recipe tunes with the
# numbers of fast), so a committed fast table gives them and only the final trainings are computed.
#   surfclass reproduce kedzierski-4w --budget results/budgets/recipe-resampled/budget.yaml --models cnn --seeds 3 \
#       --from-table results/kedzierski-4w/table.json
name: recipe_resampled
base: recipe
tuning_from: fast
resample_final: true
