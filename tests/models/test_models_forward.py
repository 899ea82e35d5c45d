"""Shapes, finite gradients and determinism for every registered model."""

from __future__ import annotations

import pytest
import torch
import torch.nn.functional as F

from surfclass.errors import ConfigError
from surfclass.models import create_model, default_params, list_models, search_space
from surfclass.models.space import CategoricalParam, Param

MODELS = ["cnn", "mamba", "rnn", "transformer"]
SEQ_LENS = [7, 8, 40, 80]


def corner(space: dict[str, Param], end: str) -> dict:
    """Every parameter of `space` at its low (first choice) or high (last choice) end."""
    if end == "low":
        return {k: p.choices[0] if isinstance(p, CategoricalParam) else p.low for k, p in space.items()}
    return {k: p.choices[-1] if isinstance(p, CategoricalParam) else p.high for k, p in space.items()}


def _configs(name: str, seq_len: int) -> dict[str, dict]:
    space = search_space(name)
    configs = {"default": {}, "low": corner(space, "low"), "high": corner(space, "high")}
    if name == "cnn":  # the deepest CNN halves 7 steps to zero; keep the rest of the corner
        configs["high"]["conv_layers"] = min(configs["high"]["conv_layers"], seq_len.bit_length() - 1)
    return configs


def _check_forward_backward(name: str, seq_len: int, input_dim: int = 11, **hparams) -> None:
    torch.manual_seed(0)
    model = create_model(name, input_dim, 5, seq_len, **hparams)
    model.train()
    x = torch.randn(3, seq_len, input_dim)
    logits = model(x)
    assert logits.shape == (3, 5)
    assert logits.dtype == torch.float32
    assert torch.isfinite(logits).all()
    F.cross_entropy(logits, torch.tensor([0, 2, 4])).backward()
    for pname, p in model.named_parameters():
        assert p.grad is not None, f"{name}: no gradient for {pname}"
        assert torch.isfinite(p.grad).all(), f"{name}: non-finite gradient for {pname}"


@pytest.mark.parametrize("name", MODELS)
@pytest.mark.parametrize("seq_len", SEQ_LENS)
@pytest.mark.parametrize("config", ["default", "low", "high"])
def test_shapes_and_gradients(name: str, seq_len: int, config: str) -> None:
    _check_forward_backward(name, seq_len, **_configs(name, seq_len)[config])


@pytest.mark.parametrize(
    ("name", "hparams"),
    [
        ("rnn", {"enc_layers": 1, "hidden_dim": 17, "dropout": 0.2}),
        ("cnn", {"conv_layers": 3, "conv_factor": 1.3, "mlp_layers": 3, "mlp_factor": 0.3, "dropout": 0.1}),
        ("transformer", {"enc_dim": 9, "enc_factor": 1.0, "num_layers": 1, "ff_factor": 1.5, "cls_layers": 2}),
        ("mamba", {"enc_dim": 10, "enc_factor": 1.3, "head_dim": 8, "d_state": 9, "ngroups": 2, "chunk_size": 16}),
        ("mamba", {"enc_layers": 1, "enc_dim": 13, "head_dim": 8, "cls_layers": 3, "dropout": 0.1}),
    ],
)
def test_other_combinations(name: str, hparams: dict) -> None:
    _check_forward_backward(name, 40, input_dim=4, **hparams)


def test_every_model_is_tested() -> None:
    assert list_models() == MODELS


def test_cnn_rejects_pooling_to_zero() -> None:
    with pytest.raises(ConfigError, match=r"seq_len=7 is too short for conv_layers=3.*at most 2 conv layers"):
        create_model("cnn", 4, 5, 7, conv_layers=3)
    create_model("cnn", 4, 5, 8, conv_layers=3)


def test_cnn_checks_input_length() -> None:
    with pytest.raises(ValueError, match="seq_len=8"):
        create_model("cnn", 4, 5, 8)(torch.randn(2, 9, 4))


def test_transformer_sizes() -> None:
    model = create_model("transformer", 4, 5, 8, enc_dim=16, enc_factor=2.0, enc_layers=2, ff_factor=3)
    layer = model.transformer.layers[0]
    assert layer.linear1.out_features == 3 * 32
    assert layer.self_attn.num_heads == 1
    assert model.positions.shape == (9, 32)
    assert "positions" not in model.state_dict()
    assert model(torch.randn(2, 5, 4)).shape == (2, 5)  # shorter windows are fine
    with pytest.raises(ValueError, match="seq_len=8"):
        model(torch.randn(2, 9, 4))


def test_rnn_embedding_is_last_encoder_width() -> None:
    model = create_model("rnn", 4, 5, 8, enc_layers=3, enc_dim=8, enc_factor=1.5, hidden_dim=20)
    assert model.gru.input_size == 18
    assert model.gru.batch_first and model.gru.num_layers == 1


def test_mamba_rounds_width_to_whole_heads() -> None:
    model = create_model("mamba", 4, 5, 8, enc_layers=2, enc_dim=9, enc_factor=1.5, head_dim=32)
    assert model.encoder.out_dim == 16  # 14 rounded up so that 2 * d_model divides into heads of 32
    assert model.block.heads == 1


@pytest.mark.parametrize("name", MODELS)
def test_determinism(name: str) -> None:
    def run(seed: int) -> tuple[dict, torch.Tensor]:
        torch.manual_seed(seed)
        model = create_model(name, 4, 5, 40, dropout=0.2)
        x = torch.randn(2, 40, 4)
        return model.state_dict(), model.train()(x)

    state_a, out_a = run(0)
    state_b, out_b = run(0)
    assert state_a.keys() == state_b.keys()
    assert all(torch.equal(state_a[k], state_b[k]) for k in state_a)
    assert torch.equal(out_a, out_b)
    state_c, _ = run(1)
    assert not all(torch.equal(state_a[k], state_c[k]) for k in state_a)


@pytest.mark.parametrize("name", MODELS)
def test_bad_hparam_values_raise_config_error(name: str) -> None:
    key = next(k for k in default_params(name) if k.endswith("_layers"))
    with pytest.raises(ConfigError, match=key):
        create_model(name, 4, 5, 8, **{key: 0})
