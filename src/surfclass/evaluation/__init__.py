"""Metrics and plots of a trained classifier."""

from surfclass.evaluation.metrics import classification_metrics

__all__ = ["classification_metrics"]
