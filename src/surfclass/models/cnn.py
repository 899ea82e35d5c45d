"""`cnn`: Conv1d blocks with expanding channels → flatten → contracting funnel MLP → linear head.

Each block is Conv1d(kernel 3, padding 1) → ReLU → MaxPool1d(2), so the time axis is floor-halved
per block and `seq_len // 2**conv_layers` steps remain for the flatten.
"""

from __future__ import annotations

from torch import Tensor, nn

from surfclass.errors import ConfigError
from surfclass.models import register_model
from surfclass.models.funnel import FunnelMLP, funnel_dims
from surfclass.models.space import FloatParam, IntParam, check_int

DEFAULT_PARAMS = {
    "conv_layers": 2,
    "conv_channels": 16,
    "conv_factor": 2.0,
    "mlp_layers": 2,
    "mlp_dim": 32,
    "mlp_factor": 0.5,
    "dropout": 0.0,
}
SEARCH_SPACE = {
    "conv_layers": IntParam(1, 3),
    "conv_channels": IntParam(8, 128, log=True),
    "conv_factor": FloatParam(1.0, 2.5),
    "mlp_layers": IntParam(1, 3),
    "mlp_dim": IntParam(16, 256, log=True),
    "mlp_factor": FloatParam(0.3, 1.0),
}
_CONV = ("conv_channels", "conv_factor", "conv_layers")
_MLP = ("mlp_dim", "mlp_factor", "mlp_layers")


@register_model("cnn")
class CNNClassifier(nn.Module):
    """1D CNN over time; the input window length must equal `seq_len` (the flatten fixes it)."""

    def __init__(
        self,
        input_dim: int,
        num_classes: int,
        seq_len: int,
        conv_layers: int = 2,
        conv_channels: int = 16,
        conv_factor: float = 2.0,
        mlp_layers: int = 2,
        mlp_dim: int = 32,
        mlp_factor: float = 0.5,
        dropout: float = 0.0,
    ) -> None:
        super().__init__()
        check_int("conv_layers", conv_layers, 1)
        check_int("mlp_dim", mlp_dim, 1)
        steps = seq_len // 2**conv_layers
        if steps == 0:
            raise ConfigError(
                f"cnn: seq_len={seq_len} is too short for conv_layers={conv_layers}: each layer halves the "
                f"sequence and seq_len // 2**{conv_layers} = 0; use at most {seq_len.bit_length() - 1} conv layers"
            )
        blocks: list[nn.Module] = []
        width = input_dim
        for channels in funnel_dims(conv_channels, conv_factor, conv_layers, _CONV):
            blocks += [nn.Conv1d(width, channels, kernel_size=3, padding=1), nn.ReLU(), nn.MaxPool1d(2)]
            width = channels
        self.seq_len = seq_len
        self.conv = nn.Sequential(*blocks)
        self.mlp = FunnelMLP(width * steps, funnel_dims(mlp_dim, mlp_factor, mlp_layers, _MLP), dropout=dropout)
        self.head = nn.Linear(self.mlp.out_dim, num_classes)

    def embed(self, x: Tensor) -> Tensor:
        """(batch, seq_len, input_dim) → the penultimate activations (batch, head input) that `head` maps to logits."""
        if x.shape[1] != self.seq_len:
            raise ValueError(f"cnn was built for seq_len={self.seq_len}, got input of length {x.shape[1]}")
        features = self.conv(x.transpose(1, 2))  # (batch, channels, steps)
        return self.mlp(features.flatten(1))

    def forward(self, x: Tensor) -> Tensor:
        """(batch, seq_len, input_dim) → logits (batch, num_classes)."""
        return self.head(self.embed(x))
