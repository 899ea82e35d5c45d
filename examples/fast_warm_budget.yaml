# The fast budget with warm starts: each set's stage-2 study first tries the best points of the sets
# before it on its view (results/ablations: "Warm starts").
#   surfclass reproduce borealtc --budget examples/fast_warm_budget.yaml --models cnn
name: fast_warm
base: fast
warm_start: true
