"""`rnn`: expanding funnel MLP per time step → single-layer GRU → linear head on the last hidden state."""

from __future__ import annotations

from torch import Tensor, nn

from surfclass.models import register_model
from surfclass.models.funnel import FunnelMLP, funnel_dims
from surfclass.models.space import FloatParam, IntParam, check_int

DEFAULT_PARAMS = {"enc_layers": 2, "enc_dim": 16, "enc_factor": 2.0, "hidden_dim": 64, "dropout": 0.0}
SEARCH_SPACE = {
    "enc_layers": IntParam(1, 3),
    "enc_dim": IntParam(8, 128, log=True),
    "enc_factor": FloatParam(1.0, 2.5),
    "hidden_dim": IntParam(16, 256, log=True),
}
_ENC = ("enc_dim", "enc_factor", "enc_layers")


@register_model("rnn")
class RNNClassifier(nn.Module):
    """GRU classifier; the embedding dim fed to the GRU is the last encoder width."""

    def __init__(
        self,
        input_dim: int,
        num_classes: int,
        seq_len: int,
        enc_layers: int = 2,
        enc_dim: int = 16,
        enc_factor: float = 2.0,
        hidden_dim: int = 64,
        dropout: float = 0.0,
    ) -> None:
        super().__init__()
        check_int("enc_layers", enc_layers, 1)
        check_int("hidden_dim", hidden_dim, 1)
        self.encoder = FunnelMLP(input_dim, funnel_dims(enc_dim, enc_factor, enc_layers, _ENC), dropout=dropout)
        self.gru = nn.GRU(self.encoder.out_dim, hidden_dim, num_layers=1, batch_first=True)
        self.head = nn.Linear(hidden_dim, num_classes)

    def embed(self, x: Tensor) -> Tensor:
        """(batch, seq_len, input_dim) → the last hidden state (batch, hidden_dim), which `head` maps to logits."""
        _, h_last = self.gru(self.encoder(x))  # h_last: (1, batch, hidden_dim)
        return h_last[0]

    def forward(self, x: Tensor) -> Tensor:
        """(batch, seq_len, input_dim) → logits (batch, num_classes)."""
        return self.head(self.embed(x))
