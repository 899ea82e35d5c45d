name: fast_warm
base: fast
warm_start: true
