"""The shared "funnel" MLP: layer widths that grow or shrink geometrically.

Rule: width i is `initial_dim * factor**i`, rounded half up to an integer and never below
`MIN_DIM` (4), so a contracting funnel never collapses to a bottleneck narrower than a few units.
A factor > 1 expands, < 1 contracts, = 1 keeps the width.
"""

from __future__ import annotations

import math

from torch import Tensor, nn

from surfclass.errors import ConfigError
from surfclass.models.space import check_float, check_int

MIN_DIM = 4
ACTIVATIONS: dict[str, type[nn.Module]] = {"gelu": nn.GELU, "relu": nn.ReLU}


def funnel_dims(
    initial_dim: float,
    factor: float,
    num_layers: int,
    names: tuple[str, str, str] = ("initial_dim", "factor", "num_layers"),
) -> list[int]:
    """Widths of a funnel: [initial_dim * factor**i for i < num_layers], rounded half up, each >= MIN_DIM.

    `names` are the caller's names for the three arguments, used in ConfigError messages.
    """
    check_float(names[0], initial_dim, 0.0, math.inf, low_open=True)
    check_float(names[1], factor, 0.0, math.inf, low_open=True)
    check_int(names[2], num_layers, 0)
    return [max(MIN_DIM, math.floor(initial_dim * factor**i + 0.5)) for i in range(num_layers)]


class FunnelMLP(nn.Module):
    """Stack of Linear → activation → Dropout over the last axis, one layer per entry of `dims`.

    Works on any leading shape, e.g. (batch, dim) or (batch, time, dim) (applied per time step).
    With empty `dims` it is the identity. `out_dim` is the width of the output.
    """

    def __init__(self, input_dim: int, dims: list[int], activation: str = "gelu", dropout: float = 0.0) -> None:
        super().__init__()
        check_int("input_dim", input_dim, 1)
        check_float("dropout", dropout, 0.0, 1.0)
        if activation not in ACTIVATIONS:
            raise ConfigError(f"activation must be one of {sorted(ACTIVATIONS)}, got {activation!r}")
        layers: list[nn.Module] = []
        width = input_dim
        for i, dim in enumerate(dims):
            check_int(f"dims[{i}]", dim, 1)
            layers += [nn.Linear(width, dim), ACTIVATIONS[activation]()]
            if dropout > 0:
                layers.append(nn.Dropout(dropout))
            width = dim
        self.net = nn.Sequential(*layers)
        self.out_dim = width

    def forward(self, x: Tensor) -> Tensor:
        """Apply the layers to the last axis of `x`."""
        return self.net(x)
