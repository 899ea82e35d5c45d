from __future__ import annotations

import pytest

from surfclass.errors import ConfigError
from surfclass.models import create_model, list_models, search_space
from surfclass.models.space import CategoricalParam, FloatParam, IntParam, check_float, check_int, sample_params


def test_params_are_frozen_data() -> None:
    p = IntParam(1, 3)
    with pytest.raises(AttributeError):
        p.low = 2  # type: ignore[misc]
    assert CategoricalParam([8, 16]).choices == (8, 16)
    assert hash(CategoricalParam([8, 16])) == hash(CategoricalParam((8, 16)))


@pytest.mark.parametrize(
    "make",
    [
        lambda: IntParam(3, 1),
        lambda: IntParam(1, 3, step=0),
        lambda: IntParam(0, 3, log=True),
        lambda: IntParam(1, 9, log=True, step=2),
        lambda: FloatParam(1.0, 0.5),
        lambda: FloatParam(0.0, 1.0, log=True),
        lambda: CategoricalParam(()),
    ],
)
def test_bad_params_raise(make) -> None:
    with pytest.raises(ConfigError):
        make()


def test_contains() -> None:
    assert IntParam(2, 10, step=2).contains(4)
    assert not IntParam(2, 10, step=2).contains(5)
    assert not IntParam(2, 10).contains(True)
    assert not IntParam(2, 10).contains(3.0)
    assert FloatParam(0.0, 0.3).contains(0.3)
    assert not FloatParam(0.0, 0.3).contains(0.31)
    assert CategoricalParam(("a", "b")).contains("b")


def test_sample_params_calls_the_trial_api(fake_trial) -> None:
    space = {
        "a": IntParam(1, 9, step=2),
        "b": IntParam(8, 128, log=True),
        "c": FloatParam(0.1, 1.0, log=True),
        "d": CategoricalParam((8, 16, 32)),
    }
    trial = fake_trial()
    params = sample_params(space, trial)
    assert list(params) == ["a", "b", "c", "d"]
    assert trial.calls == [
        ("int", "a", 1, 9, 2, False),
        ("int", "b", 8, 128, 1, True),
        ("float", "c", 0.1, 1.0, True),
        ("categorical", "d", (8, 16, 32)),
    ]
    assert all(space[k].contains(v) for k, v in params.items())


def test_sample_params_rejects_non_params(fake_trial) -> None:
    with pytest.raises(ConfigError, match="'x'"):
        sample_params({"x": (1, 2)}, fake_trial())  # type: ignore[dict-item]


def test_no_learning_rate_in_model_spaces() -> None:
    for name in list_models():
        assert not {"lr", "learning_rate"} & set(search_space(name))


@pytest.mark.parametrize("name", ["cnn", "mamba", "rnn", "transformer"])
@pytest.mark.parametrize("seq_len", [8, 80])
def test_sampled_params_are_in_space_and_accepted(fake_trial, name: str, seq_len: int) -> None:
    space = search_space(name)
    for seed in range(6):
        params = sample_params(space, fake_trial(seed=seed))
        assert set(params) == set(space)
        assert all(space[k].contains(v) for k, v in params.items()), params
        create_model(name, 11, 5, seq_len, **params)
    for mode in ("low", "high"):
        create_model(name, 4, 5, seq_len, **sample_params(space, fake_trial(mode)))


def test_checks_name_the_parameter() -> None:
    assert check_int("layers", 2, 1) == 2
    with pytest.raises(ConfigError, match=r"layers must be an integer >= 1, got 0"):
        check_int("layers", 0, 1)
    with pytest.raises(ConfigError, match="layers"):
        check_int("layers", 2.0, 1)
    with pytest.raises(ConfigError, match=r"dropout must be a number in \[0.0, 1.0\], got 1.5"):
        check_float("dropout", 1.5, 0.0, 1.0)
    with pytest.raises(ConfigError, match="factor"):
        check_float("factor", 0.0, 0.0, 3.0, low_open=True)
