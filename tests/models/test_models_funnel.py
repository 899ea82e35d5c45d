from __future__ import annotations

import pytest
import torch
from torch import nn

from surfclass.errors import ConfigError
from surfclass.models.funnel import MIN_DIM, FunnelMLP, funnel_dims


def test_funnel_dims_expand_contract_and_floor() -> None:
    assert funnel_dims(16, 2.0, 3) == [16, 32, 64]
    assert funnel_dims(10, 1.5, 3) == [10, 15, 23]  # 22.5 rounds half up
    assert funnel_dims(64, 0.5, 3) == [64, 32, 16]
    assert funnel_dims(8, 0.3, 3) == [8, MIN_DIM, MIN_DIM]
    assert funnel_dims(12.4, 1.0, 2) == [12, 12]
    assert funnel_dims(32, 2.0, 0) == []


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((0, 2.0, 2), "enc_dim"),
        ((8, -1.0, 2), "enc_factor"),
        ((8, 2.0, -1), "enc_layers"),
        ((8, 2.0, 1.5), "enc_layers"),
    ],
)
def test_funnel_dims_errors_name_the_caller_param(args, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        funnel_dims(*args, names=("enc_dim", "enc_factor", "enc_layers"))


def test_funnel_mlp_layers_and_shapes() -> None:
    mlp = FunnelMLP(5, [8, 16], activation="relu", dropout=0.2)
    kinds = [type(m) for m in mlp.net]
    assert kinds == [nn.Linear, nn.ReLU, nn.Dropout, nn.Linear, nn.ReLU, nn.Dropout]
    assert mlp.out_dim == 16
    assert mlp(torch.randn(3, 7, 5)).shape == (3, 7, 16)
    assert [type(m) for m in FunnelMLP(5, [8]).net] == [nn.Linear, nn.GELU]


def test_funnel_mlp_empty_is_identity() -> None:
    mlp = FunnelMLP(6, [])
    x = torch.randn(2, 6)
    assert mlp.out_dim == 6
    assert torch.equal(mlp(x), x)


def test_funnel_mlp_bad_config() -> None:
    with pytest.raises(ConfigError, match=r"activation.*'tanh'"):
        FunnelMLP(4, [8], activation="tanh")
    with pytest.raises(ConfigError, match="dropout"):
        FunnelMLP(4, [8], dropout=1.5)
    with pytest.raises(ConfigError, match="input_dim"):
        FunnelMLP(0, [8])
