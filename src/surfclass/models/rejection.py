"""The Mahalanobis unknown-surface score, computed beside the logits by every runtime of a bundle that rejects with it.

A model's penultimate activations (`embed`) of the training windows give one mean per class and a covariance
shared by the classes; a window's score is minus its smallest squared Mahalanobis distance to a class mean
(high for windows like the training ones). An ensemble scores with each member's own statistics and averages.
The statistics are kept as a whitening matrix W (W Wᵀ = the covariance's inverse) and the whitened class means,
so a distance is a sum of squares in float32, never a difference of large numbers.
"""

from __future__ import annotations

import numpy as np
import torch
from numpy.typing import NDArray
from torch import Tensor, nn

from surfclass.models.ensemble import mean_probability_logits, members_of

#: added to the covariance's diagonal before it is inverted (penultimate units can be constant, e.g. dead ReLUs)
RIDGE = 1e-6
#: the weights-file prefix of the Mahalanobis statistics
PREFIX = "rejection."


class MahalanobisScore(nn.Module):
    """Penultimate activations (batch, dim) → minus the smallest squared Mahalanobis distance to a class mean."""

    def __init__(self, whitening: Tensor, centres: Tensor) -> None:
        super().__init__()
        self.register_buffer("whitening", whitening)  # (dim, dim)
        self.register_buffer("centres", centres)  # (classes, dim): the class means times `whitening`

    @classmethod
    def fit(cls, features: NDArray, labels: NDArray, num_classes: int) -> MahalanobisScore:
        """Class means and the shared covariance of training activations (in float64, stored as float32); a
        ValueError when a class has no training window."""
        features = np.asarray(features, dtype=np.float64)
        counts = np.bincount(labels, minlength=num_classes)
        if (counts == 0).any():
            raise ValueError(f"class {int(np.argmin(counts))} has no training window to fit its Mahalanobis mean")
        means = np.stack([features[labels == c].mean(axis=0) for c in range(num_classes)])
        centred = features - means[labels]
        variances, vectors = np.linalg.eigh(centred.T @ centred / max(len(features) - 1, 1))
        whitening = vectors / np.sqrt(np.maximum(variances, 0.0) + RIDGE)
        return cls(torch.from_numpy(whitening).float(), torch.from_numpy(means @ whitening).float())

    def forward(self, features: Tensor) -> Tensor:
        whitened = features.float() @ self.whitening
        distances = ((whitened[:, None, :] - self.centres) ** 2).sum(dim=-1)  # (batch, classes)
        return -distances.amin(dim=1)


class ScoredModel(nn.Module):
    """A model (or ensemble) → (logits divided by `temperature`, Mahalanobis score): what a bundle that rejects
    with the Mahalanobis score runs."""

    def __init__(self, model: nn.Module, scores: list[MahalanobisScore], temperature: float = 1.0) -> None:
        super().__init__()
        self.members = members_of(model)
        if len(scores) != len(self.members):
            raise ValueError(f"{len(self.members)} model(s) but {len(scores)} Mahalanobis score(s)")
        self.model = model
        self.scores = nn.ModuleList(scores)
        self.temperature = float(temperature)

    def forward(self, x: Tensor) -> tuple[Tensor, Tensor]:
        embedded = [member.embed(x) for member in self.members]
        logits = [member.head(h) for member, h in zip(self.members, embedded, strict=True)]
        combined = mean_probability_logits(logits) if len(logits) > 1 else logits[0]
        scores = torch.stack([score(h) for score, h in zip(self.scores, embedded, strict=True)])
        return combined / self.temperature, scores.mean(dim=0)


def score_tensors(scores: list[MahalanobisScore]) -> dict[str, Tensor]:
    """The scores' statistics under the names the weights file keeps them: `rejection.<member>.<name>`."""
    return {f"{PREFIX}{k}.{name}": t for k, score in enumerate(scores) for name, t in score.state_dict().items()}


def split_score_tensors(tensors: dict[str, Tensor], members: int) -> tuple[dict[str, Tensor], list[MahalanobisScore]]:
    """A weights file's tensors → (the model's, the members' Mahalanobis scores); no scores when it has none."""
    model = {name: t for name, t in tensors.items() if not name.startswith(PREFIX)}
    if len(model) == len(tensors):
        return model, []
    scores = [
        MahalanobisScore(tensors[f"{PREFIX}{k}.whitening"], tensors[f"{PREFIX}{k}.centres"]) for k in range(members)
    ]
    return model, scores


def score_shapes(model: nn.Module, num_classes: int) -> dict[str, tuple[int, ...]]:
    """The shapes of the `rejection.*` tensors a Mahalanobis bundle of `model` holds (its members' head widths)."""
    shapes = {}
    for k, member in enumerate(members_of(model)):
        dim = member.head.in_features
        shapes[f"{PREFIX}{k}.whitening"], shapes[f"{PREFIX}{k}.centres"] = (dim, dim), (num_classes, dim)
    return shapes
