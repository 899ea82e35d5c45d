"""Hyper-parameter tuning with Optuna: window length first, then model hyper-parameters and learning rate."""

from surfclass.tuning.tuner import STAGES, TuneConfig, TuneResult, finished_trial_seconds, tune

__all__ = ["STAGES", "TuneConfig", "TuneResult", "finished_trial_seconds", "tune"]
