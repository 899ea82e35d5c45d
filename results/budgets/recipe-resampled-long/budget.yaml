# recipe_resampled with a longer first round of training (48 epochs, then up to 24 more): its studies, window
# lengths and baseline cells are those of `fast` (`tuning_from` a built-in budget allows its own schedule).
#   surfclass reproduce kedzierski-4w --budget results/budgets/recipe-resampled-long/budget.yaml --models cnn \
#       --sets set_1,set_3 --from-table results/kedzierski-4w/table.json
name: recipe_resampled_long
base: recipe
tuning_from: fast
resample_final: true
epochs: 48
