"""Classical baselines trained and bundled like the deep models, on the same windows, splits and scaling.

- `minirocket`: MiniRocket features (aeon) + a ridge classifier on standardised features;
- `gbm`: per-window summary statistics and band energies per channel + LightGBM.

They are not PyTorch modules: the model registry (`surfclass.models`, kind `baseline`) names them and
hands `surfclass.training.train` and `surfclass.load` their `fit` (`fit.fit_baseline`) and `load`
(`predictor.load_baseline`) functions. Both need the `baselines` extra (aeon, lightgbm).
"""
