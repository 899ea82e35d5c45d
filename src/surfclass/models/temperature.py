"""A trained model whose logits are divided by a fitted temperature (`surfclass.evaluation.calibration`)."""

from __future__ import annotations

from torch import Tensor, nn


class TemperatureScaled(nn.Module):
    """`model(x) / temperature`: the same most likely class, calibrated probabilities after a softmax.

    The temperature is a plain attribute, not a buffer: the weights file holds the bare model's tensors
    and the temperature lives in bundle.json.
    """

    def __init__(self, model: nn.Module, temperature: float) -> None:
        super().__init__()
        if not temperature > 0:
            raise ValueError(f"a temperature must be positive, got {temperature!r}")
        self.model = model
        self.temperature = float(temperature)

    def forward(self, x: Tensor) -> Tensor:
        return self.model(x) / self.temperature


def with_temperature(model: nn.Module, temperature: float) -> nn.Module:
    """`model` itself at temperature 1, else wrapped in `TemperatureScaled`."""
    return model if temperature == 1.0 else TemperatureScaled(model, temperature)
