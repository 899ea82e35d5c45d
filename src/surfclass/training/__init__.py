"""Training: configuration, the engine and resumable checkpoints."""

from surfclass.training.config import TrainConfig
from surfclass.training.trainer import RunResult, train

__all__ = ["RunResult", "TrainConfig", "train"]
