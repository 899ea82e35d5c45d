"""Hyper-parameter tuning with Optuna: window length first, then model hyper-parameters and learning rate."""

from surfclass.tuning.tuner import STAGES, TuneConfig, TuneResult, tune

__all__ = ["STAGES", "TuneConfig", "TuneResult", "tune"]
