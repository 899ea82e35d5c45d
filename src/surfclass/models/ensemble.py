"""Ensembles of one model's members whose probabilities are averaged (cross-fitted training, `--ensemble K`)."""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn


class Ensemble(nn.Module):
    """Members of the same architecture; the output is the log of their mean class probability.

    Its softmax is the members' mean probability, so an ensemble is used wherever a single model's
    logits are (training losses, predictors, ONNX export). Weights are saved as `members.<i>.<name>`.
    """

    def __init__(self, members: list[nn.Module]) -> None:
        super().__init__()
        if len(members) < 2:
            raise ValueError(f"an ensemble needs at least two members, got {len(members)}")
        self.members = nn.ModuleList(members)

    def forward(self, x: Tensor) -> Tensor:
        return mean_probability_logits([m(x) for m in self.members])


def members_of(model: nn.Module) -> list[nn.Module]:
    """An ensemble's members, or the model itself as the one member of a single model."""
    return list(model.members) if isinstance(model, Ensemble) else [model]


def mean_probability_logits(logits: list[Tensor]) -> Tensor:
    """The log of the mean class probability of several models' logits (its softmax is their mean probability)."""
    log_probabilities = torch.stack([torch.log_softmax(values.float(), dim=-1) for values in logits])
    return torch.logsumexp(log_probabilities, dim=0) - math.log(len(logits))
