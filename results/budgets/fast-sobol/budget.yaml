# The fast budget with a Sobol start in every study (seeded per study), instead of the seeded random
# start that offers every study of one model the same points.
name: fast_sobol
base: fast
tuning_design: sobol
