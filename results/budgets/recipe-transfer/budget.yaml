# The recipe budget whose deep cells also screen the best stage-2 points of their view's other sets (`transfer`):
# member 0 of each candidate's ensemble trains on the final schedule, the highest validation accuracy is completed.
# Its studies, window lengths and baseline cells are those of `fast` (`tuning_from`), so a committed fast table gives
# the window lengths and the studies are cheap to derive again.
#   surfclass reproduce kedzierski-6w --budget results/budgets/recipe-transfer/budget.yaml --models cnn \
#       --from-table results/kedzierski-6w/table.json
name: recipe_transfer
base: recipe
tuning_from: fast
transfer: true
