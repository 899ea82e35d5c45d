# recipe_resampled_transfer that leaves a cell's own tuned point only for one whose validation accuracy is higher
# by more than 2 standard errors of the paired difference (member 0's validation windows, grouped by chunk).
# Its studies, window lengths and baseline cells are those of `fast` (`tuning_from`); its screened members are
# those of recipe_resampled_transfer (the same trainings), so only a changed choice trains more.
#   surfclass reproduce kedzierski-6w --budget results/budgets/recipe-resampled-transfer-2se/budget.yaml \
#       --models cnn --from-table results/kedzierski-6w/table.json
name: recipe_resampled_transfer_2se
base: recipe
tuning_from: fast
resample_final: true
transfer: true
transfer_margin: 2
