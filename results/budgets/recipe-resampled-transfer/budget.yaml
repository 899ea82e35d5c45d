# recipe_resampled whose deep cells also screen the best stage-2 points of their view's other sets (`transfer`):
# member 0 of each candidate's ensemble trains on the final schedule, the highest validation accuracy is completed.
# Its studies, window lengths and baseline cells are those of `fast` (`tuning_from`).
#   surfclass reproduce kedzierski-4w --budget results/budgets/recipe-resampled-transfer/budget.yaml --models cnn \
#       --seeds 3 --from-table results/kedzierski-4w/table.json
name: recipe_resampled_transfer
base: recipe
tuning_from: fast
resample_final: true
transfer: true
