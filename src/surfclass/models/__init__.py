"""Model registry (timm style): models register under a name and are built from hyper-parameters.

    @register_model("rnn")
    class RNNClassifier(nn.Module):
        def __init__(self, input_dim, num_classes, seq_len, *, hidden_dim=64, ...): ...

Every model takes input (batch, seq_len, input_dim) float32 and returns logits (batch, num_classes).
Each model module declares `DEFAULT_PARAMS` (the full untuned configuration) and `SEARCH_SPACE`
(the tunable subset, as Params); the learning rate is not part of a model's space.
"""

from __future__ import annotations

import inspect
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

from torch import nn

from surfclass.errors import ConfigError
from surfclass.models.space import CategoricalParam, FloatParam, IntParam, Param, check_int, sample_params

_FIXED_ARGS = ("input_dim", "num_classes", "seq_len")


@dataclass(frozen=True)
class _Entry:
    builder: Callable[..., nn.Module]
    hparams: tuple[str, ...]  # every keyword the builder accepts besides the fixed arguments
    defaults: dict[str, Any]
    space: dict[str, Param]


_REGISTRY: dict[str, _Entry] = {}
T = TypeVar("T", bound=Callable[..., nn.Module])


def register_model(
    name: str, *, defaults: dict[str, Any] | None = None, space: dict[str, Param] | None = None
) -> Callable[[T], T]:
    """Decorator registering a model class or builder `f(input_dim, num_classes, seq_len, **hparams)`.

    `defaults` and `space` default to the `DEFAULT_PARAMS` and `SEARCH_SPACE` of the module that
    defines the decorated object (they must be defined above it).
    """

    def decorate(builder: T) -> T:
        if name in _REGISTRY:
            raise ConfigError(f"model {name!r} is already registered")
        module = sys.modules[builder.__module__]
        entry_defaults = dict(defaults if defaults is not None else getattr(module, "DEFAULT_PARAMS", {}))
        entry_space = dict(space if space is not None else getattr(module, "SEARCH_SPACE", {}))
        params = inspect.signature(builder).parameters
        missing = [arg for arg in _FIXED_ARGS if arg not in params]
        if missing:
            raise ConfigError(f"model {name!r}: builder must accept {', '.join(_FIXED_ARGS)}; missing {missing}")
        hparams = tuple(p for p in params if p not in _FIXED_ARGS)
        for label, keys in (("DEFAULT_PARAMS", entry_defaults), ("SEARCH_SPACE", entry_space)):
            unknown = sorted(set(keys) - set(hparams))
            if unknown:
                raise ConfigError(f"model {name!r}: {label} names unknown hyper-parameters {unknown}")
        _REGISTRY[name] = _Entry(builder, hparams, entry_defaults, entry_space)
        return builder

    return decorate


def _entry(name: str) -> _Entry:
    if name not in _REGISTRY:
        raise ConfigError(f"unknown model {name!r}; valid models: {', '.join(list_models())}")
    return _REGISTRY[name]


def list_models() -> list[str]:
    """Names of the registered models, sorted."""
    return sorted(_REGISTRY)


def default_params(name: str) -> dict[str, Any]:
    """A copy of the untuned default hyper-parameters of model `name`."""
    return dict(_entry(name).defaults)


def search_space(name: str) -> dict[str, Param]:
    """A copy of the search space of model `name` ({hparam: Param}); the tuner adds the learning rate."""
    return dict(_entry(name).space)


def create_model(name: str, input_dim: int, num_classes: int, seq_len: int, **hparams: Any) -> nn.Module:
    """Build model `name` for windows (seq_len, input_dim) and `num_classes` classes.

    `hparams` override the model's defaults; an unknown name raises ConfigError listing the valid ones.
    """
    entry = _entry(name)
    check_int("input_dim", input_dim, 1)
    check_int("num_classes", num_classes, 2)
    check_int("seq_len", seq_len, 1)
    unknown = sorted(set(hparams) - set(entry.hparams))
    if unknown:
        raise ConfigError(
            f"model {name!r} has no hyper-parameter(s) {', '.join(map(repr, unknown))}; "
            f"valid ones: {', '.join(entry.hparams)}"
        )
    return entry.builder(input_dim, num_classes, seq_len, **{**entry.defaults, **hparams})


# Importing the model modules registers them.
from surfclass.models import cnn, mamba, rnn, transformer  # noqa: E402

__all__ = [
    "CategoricalParam",
    "FloatParam",
    "IntParam",
    "Param",
    "cnn",
    "create_model",
    "default_params",
    "list_models",
    "mamba",
    "register_model",
    "rnn",
    "sample_params",
    "search_space",
    "transformer",
]
