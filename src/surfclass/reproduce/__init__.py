"""Reproduction of the paper's tables: tune, train and evaluate every cell, then write the report."""

from surfclass.reproduce.budgets import BUDGETS, Budget, get_budget
from surfclass.reproduce.report import write_report
from surfclass.reproduce.runner import DEEP_MODELS, ReproduceConfig, Reproduction, reproduce

__all__ = [
    "BUDGETS",
    "DEEP_MODELS",
    "Budget",
    "ReproduceConfig",
    "Reproduction",
    "get_budget",
    "reproduce",
    "write_report",
]
