from __future__ import annotations

import inspect

import pytest
import torch
from torch import nn

import surfclass.models as models
from surfclass.errors import ConfigError
from surfclass.models import create_model, default_params, list_models, register_model, search_space
from surfclass.models.space import IntParam

MODELS = ["cnn", "mamba", "rnn", "transformer"]


def test_list_models() -> None:
    assert list_models() == MODELS


def test_unknown_model_lists_valid_names() -> None:
    with pytest.raises(ConfigError, match=r"unknown model 'lstm'; valid models: cnn, mamba, rnn, transformer"):
        create_model("lstm", 4, 5, 8)
    for query in (default_params, search_space):
        with pytest.raises(ConfigError, match="valid models"):
            query("lstm")


def test_unknown_hparam_lists_valid_ones() -> None:
    with pytest.raises(ConfigError, match=r"'rnn' has no hyper-parameter\(s\) 'hiden_dim'; valid ones: .*hidden_dim"):
        create_model("rnn", 4, 5, 8, hiden_dim=32)


@pytest.mark.parametrize(("arg", "value"), [("input_dim", 0), ("num_classes", 1), ("seq_len", 0)])
def test_bad_fixed_arguments(arg: str, value: int) -> None:
    kwargs = {"input_dim": 4, "num_classes": 5, "seq_len": 8, arg: value}
    with pytest.raises(ConfigError, match=arg):
        create_model("rnn", **kwargs)


@pytest.mark.parametrize("name", MODELS)
def test_defaults_and_space_are_copies_and_complete(name: str) -> None:
    defaults = default_params(name)
    defaults["x"] = 1
    assert "x" not in default_params(name)
    builder = models._REGISTRY[name].builder
    hparams = [p for p in inspect.signature(builder).parameters if p not in ("input_dim", "num_classes", "seq_len")]
    assert set(default_params(name)) == set(hparams), "DEFAULT_PARAMS lists every hyper-parameter"
    assert set(search_space(name)) <= set(hparams)
    assert all(search_space(name)[k].contains(v) for k, v in default_params(name).items() if k in search_space(name))


@pytest.mark.parametrize("name", MODELS)
def test_default_models_are_small(name: str) -> None:
    count = sum(p.numel() for p in create_model(name, 11, 5, 80).parameters())
    assert 10_000 <= count <= 50_000


def test_override_changes_the_model() -> None:
    model = create_model("rnn", 4, 5, 8, hidden_dim=24)
    assert model.gru.hidden_size == 24


def test_register_custom_builder_and_duplicates() -> None:
    @register_model("_tiny", defaults={"width": 3}, space={"width": IntParam(1, 4)})
    def tiny(input_dim: int, num_classes: int, seq_len: int, width: int = 3) -> nn.Module:
        return nn.Sequential(nn.Flatten(), nn.Linear(input_dim * seq_len, width), nn.Linear(width, num_classes))

    try:
        assert "_tiny" in list_models()
        assert create_model("_tiny", 2, 3, 4)(torch.randn(5, 4, 2)).shape == (5, 3)
        assert create_model("_tiny", 2, 3, 4, width=2)[1].out_features == 2
        with pytest.raises(ConfigError, match="already registered"):
            register_model("_tiny")(tiny)
    finally:
        models._REGISTRY.pop("_tiny", None)


def test_register_rejects_bad_builders() -> None:
    with pytest.raises(ConfigError, match="must accept"):
        register_model("_bad", defaults={})(lambda input_dim, seq_len: nn.Identity())
    with pytest.raises(ConfigError, match=r"unknown hyper-parameters \['depth'\]"):
        register_model("_bad", defaults={"depth": 2})(lambda input_dim, num_classes, seq_len: nn.Identity())
    assert "_bad" not in list_models()


def test_gru_is_an_alias_of_the_registered_rnn():
    from surfclass.models import canonical_name, model_kind
    from surfclass.training import TrainConfig
    from surfclass.tuning import TuneConfig

    assert canonical_name("gru") == "rnn" and canonical_name("cnn") == "cnn" and model_kind("gru") == "deep"
    assert type(create_model("gru", 3, 2, 8)) is type(create_model("rnn", 3, 2, 8))
    gru = TrainConfig(dataset="borealtc", model="gru", features="set_1")
    assert gru == TrainConfig(dataset="borealtc", model="rnn", features="set_1") and gru.run_name().startswith("rnn-")
    assert TuneConfig.from_options(dataset="borealtc", model="gru", features="set_1").study_name.startswith(
        "borealtc-rnn-"
    )
    with pytest.raises(ConfigError, match=r"unknown model 'lstm'; valid models: cnn, mamba, rnn, transformer, gbm"):
        TrainConfig(dataset="borealtc", model="lstm", features="set_1")
