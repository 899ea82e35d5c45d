"""Published accuracies of the paper's tables (`reference.yaml`), to print beside ours."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from importlib import resources

import yaml


@dataclass(frozen=True)
class Reference:
    """One paper table: its rows, stage-1 sets, the authors' best (bolding threshold) and accuracies."""

    dataset: str
    table: str
    source: str
    sets: tuple[str, ...]
    representative: dict[str, str]
    authors_best: float
    authors_best_source: str
    accuracy: dict[str, dict[str, float]]  # feature set -> model -> accuracy

    def value(self, features: str, model: str) -> float | None:
        return self.accuracy.get(features, {}).get(model)

    def best(self, features: str) -> float | None:
        values = self.accuracy.get(features)
        return max(values.values()) if values else None


@cache
def references() -> dict[str, Reference]:
    raw = yaml.safe_load((resources.files("surfclass.reproduce") / "reference.yaml").read_text())
    return {
        name: Reference(
            dataset=name,
            table=entry["table"],
            source=entry["source"],
            sets=tuple(entry["sets"]),
            representative=dict(entry["representative"]),
            authors_best=float(entry["authors_best"]["accuracy"]),
            authors_best_source=entry["authors_best"]["source"],
            accuracy={s: {m: float(v) for m, v in row.items()} for s, row in entry["accuracy"].items()},
        )
        for name, entry in raw.items()
    }


def reference_for(dataset: str) -> Reference | None:
    """The paper table of a dataset, or None for datasets the paper did not use."""
    return references().get(dataset)
