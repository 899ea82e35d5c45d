"""`transformer`: expanding MLP encoder → [CLS] + sinusoidal positions → TransformerEncoder → MLP on CLS → head.

The encoder uses one attention head, pre-norm layers (with a final LayerNorm) and a feed-forward
width of `ff_factor * d_model`, where d_model is the last width of the input encoder.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

from surfclass.models import register_model
from surfclass.models.funnel import FunnelMLP, funnel_dims
from surfclass.models.space import FloatParam, IntParam, check_float, check_int

DEFAULT_PARAMS = {
    "enc_layers": 2,
    "enc_dim": 16,
    "enc_factor": 2.0,
    "num_layers": 2,
    "ff_factor": 2,
    "dropout": 0.0,
    "cls_layers": 1,
    "cls_factor": 0.5,
}
SEARCH_SPACE = {
    "enc_layers": IntParam(1, 3),
    "enc_dim": IntParam(8, 64, log=True),  # d_model up to 256: it sizes every matrix after the encoder
    "enc_factor": FloatParam(1.0, 2.0),
    "num_layers": IntParam(1, 4),
    "ff_factor": IntParam(1, 4),
    "dropout": FloatParam(0.0, 0.3),
    "cls_layers": IntParam(1, 3),
    "cls_factor": FloatParam(0.3, 1.0),
}
_ENC = ("enc_dim", "enc_factor", "enc_layers")
_CLS = ("cls_factor", "cls_factor", "cls_layers")


def sinusoidal_encoding(num_positions: int, dim: int) -> Tensor:
    """(num_positions, dim) table: sin on even columns, cos on odd ones (Vaswani et al.); any dim >= 1."""
    position = torch.arange(num_positions, dtype=torch.float32)[:, None]
    freq = torch.exp(torch.arange(0, dim, 2, dtype=torch.float32) * (-math.log(10000.0) / dim))
    table = torch.zeros(num_positions, dim)
    table[:, 0::2] = torch.sin(position * freq)
    table[:, 1::2] = torch.cos(position * freq[: dim // 2])
    return table


@register_model("transformer")
class TransformerClassifier(nn.Module):
    """Transformer encoder classifier reading the state of a learnable [CLS] token."""

    def __init__(
        self,
        input_dim: int,
        num_classes: int,
        seq_len: int,
        enc_layers: int = 2,
        enc_dim: int = 16,
        enc_factor: float = 2.0,
        num_layers: int = 2,
        ff_factor: float = 2,
        dropout: float = 0.0,
        cls_layers: int = 1,
        cls_factor: float = 0.5,
    ) -> None:
        super().__init__()
        check_int("enc_layers", enc_layers, 1)
        check_int("num_layers", num_layers, 1)
        check_float("ff_factor", ff_factor, 0.0, math.inf, low_open=True)
        check_float("dropout", dropout, 0.0, 1.0)
        self.encoder = FunnelMLP(input_dim, funnel_dims(enc_dim, enc_factor, enc_layers, _ENC), dropout=dropout)
        d_model = self.encoder.out_dim
        self.cls_token = nn.Parameter(torch.randn(1, 1, d_model) * 0.02)
        self.register_buffer("positions", sinusoidal_encoding(seq_len + 1, d_model), persistent=False)
        layer = nn.TransformerEncoderLayer(
            d_model,
            nhead=1,
            dim_feedforward=max(1, round(ff_factor * d_model)),
            dropout=dropout,
            activation="gelu",
            batch_first=True,
            norm_first=True,
        )
        self.transformer = nn.TransformerEncoder(
            layer, num_layers, norm=nn.LayerNorm(d_model), enable_nested_tensor=False
        )
        cls_dims = funnel_dims(d_model * cls_factor, cls_factor, cls_layers, _CLS)
        self.classifier = FunnelMLP(d_model, cls_dims, dropout=dropout)
        self.head = nn.Linear(self.classifier.out_dim, num_classes)

    def embed(self, x: Tensor) -> Tensor:
        """(batch, length <= seq_len, input_dim) → the penultimate activations (batch, head input) of the CLS token."""
        if x.shape[1] + 1 > self.positions.shape[0]:
            raise ValueError(f"transformer was built for seq_len={self.positions.shape[0] - 1}, got {x.shape[1]}")
        h = self.encoder(x)
        h = torch.cat([self.cls_token.expand(h.shape[0], -1, -1), h], dim=1)
        h = self.transformer(h + self.positions[: h.shape[1]])
        return self.classifier(h[:, 0])

    def forward(self, x: Tensor) -> Tensor:
        """(batch, length <= seq_len, input_dim) → logits (batch, num_classes)."""
        return self.head(self.embed(x))
