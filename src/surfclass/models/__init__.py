"""Model registry (timm style): models register under a name and are built from hyper-parameters.

Two kinds of model: `deep` PyTorch modules registered here, and the classical `baseline`s (`gbm`,
`minirocket`), whose code lives in `surfclass.baselines` and needs the `baselines` extra; the registry
names them, imports their modules on first use and hands training and loading their `fit` and `load`
functions (`baseline_function`), so the layers below `surfclass.baselines` never import it.

    @register_model("rnn")
    class RNNClassifier(nn.Module):
        def __init__(self, input_dim, num_classes, seq_len, *, hidden_dim=64, ...): ...

Every model takes input (batch, seq_len, input_dim) float32 and returns logits (batch, num_classes); its
`embed(x)` gives the penultimate activations that its linear `head` maps to them.
Each model module declares `DEFAULT_PARAMS` (the full untuned configuration) and `SEARCH_SPACE`
(the tunable subset, as Params); the learning rate is not part of a model's space.
"""

from __future__ import annotations

import importlib
import inspect
import sys
from collections.abc import Callable
from dataclasses import dataclass
from types import ModuleType
from typing import TYPE_CHECKING, Any, TypeVar

from surfclass.errors import ConfigError
from surfclass.models.space import CategoricalParam, FloatParam, IntParam, Param, check_int, sample_params

if TYPE_CHECKING:
    from torch import nn

_FIXED_ARGS = ("input_dim", "num_classes", "seq_len")
#: the built-in deep models, each registered under the name of its module when that is imported (on first use
#: of the registry, so that importing `surfclass.models`, e.g. for the baselines' names, does not load PyTorch)
BUILTIN_MODULES = ("cnn", "mamba", "rnn", "transformer")
_builtin_registered = False


@dataclass(frozen=True)
class _Entry:
    builder: Callable[..., nn.Module]
    hparams: tuple[str, ...]  # every keyword the builder accepts besides the fixed arguments
    defaults: dict[str, Any]
    space: dict[str, Param]


_REGISTRY: dict[str, _Entry] = {}
T = TypeVar("T", bound="Callable[..., nn.Module]")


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


def register_builtin_models() -> None:
    """Import the built-in model modules (they register themselves), once."""
    global _builtin_registered
    if not _builtin_registered:
        for module in BUILTIN_MODULES:
            importlib.import_module(f"surfclass.models.{module}")
        _builtin_registered = True


#: other names users give models: the GRU is registered as `rnn`, the name the paper's tables and every bundle
#: and run directory use
ALIASES = {"gru": "rnn"}


def canonical_name(name: str) -> str:
    """The registered name of a model given by its name or an alias (`gru` → `rnn`)."""
    return ALIASES.get(name, name)


def _entry(name: str) -> _Entry:
    register_builtin_models()
    name = canonical_name(name)
    if name not in _REGISTRY:
        raise ConfigError(f"unknown model {name!r}; valid models: {', '.join(list_models())}")
    return _REGISTRY[name]


def list_models() -> list[str]:
    """Names of the registered deep models, sorted."""
    register_builtin_models()
    return sorted(_REGISTRY)


#: the classical baselines, as given to `TrainConfig.model` / `surfclass train --model`, and the third-party
#: package each needs (the `baselines` extra)
BASELINES = ("gbm", "minirocket")
#: the scores a bundle can reject unknown surfaces with: the top calibrated class probability (every model), or
#: minus the Mahalanobis distance of a deep model's penultimate layer to the nearest class mean
#: (`surfclass.models.rejection`)
MAX_PROBABILITY, MAHALANOBIS = "max_probability", "mahalanobis"
REJECTION_SCORES = (MAX_PROBABILITY, MAHALANOBIS)
_BASELINE_REQUIRES = {"gbm": "lightgbm", "minirocket": "aeon"}
#: what `baseline_function` hands out: where baselines are fitted into a run directory and loaded from a bundle
_BASELINE_FUNCTIONS = {
    "fit": ("surfclass.baselines.fit", "fit_baseline"),
    "load": ("surfclass.baselines.predictor", "load_baseline"),
}
INSTALL_HINT = 'pip install "surfclass[baselines]"'


def model_kind(name: str) -> str:
    """`deep` for a registered PyTorch model, `baseline` for a classical baseline; a ConfigError otherwise."""
    if canonical_name(name) in list_models():
        return "deep"
    if name in BASELINES:
        return "baseline"
    raise ConfigError(f"unknown model {name!r}; valid models: {', '.join([*list_models(), *BASELINES])}")


def is_deep_model(name: str) -> bool:
    """Whether `name` (or its alias) is a deep model, without importing PyTorch: a built-in one (its module is
    named like it) or one registered already."""
    name = canonical_name(name)
    return name in BUILTIN_MODULES or name in _REGISTRY


def is_baseline(name: str) -> bool:
    """True when `name` is a classical baseline rather than a registered PyTorch model."""
    return name in BASELINES


def baseline_module(name: str) -> ModuleType:
    """The module implementing baseline `name`; a ConfigError naming the extra when its package is missing."""
    if not is_baseline(name):
        raise ConfigError(f"unknown baseline {name!r}; valid baselines: {', '.join(BASELINES)}")
    package = _BASELINE_REQUIRES[name]
    try:
        importlib.import_module(package)
    except ImportError:
        raise ConfigError(f"the {name} baseline needs the {package} package: {INSTALL_HINT}") from None
    return importlib.import_module(f"surfclass.baselines.{name}")


def baseline_params(name: str, given: dict[str, Any]) -> dict[str, Any]:
    """Baseline `name`'s `DEFAULT_PARAMS` overridden by `given`; a ConfigError for a name it does not have."""
    defaults = baseline_module(name).DEFAULT_PARAMS
    unknown = sorted(set(given) - set(defaults))
    if unknown:
        raise ConfigError(
            f"baseline {name!r} has no parameter(s) {', '.join(map(repr, unknown))}; valid ones: {', '.join(defaults)}"
        )
    return {**defaults, **given}


def baseline_function(job: str) -> Callable[..., Any]:
    """The baselines' `fit` (`fit_baseline(config, run_dir, workdir, progress)`) or `load`
    (`load_baseline(run_dir, meta)`) function."""
    module, name = _BASELINE_FUNCTIONS[job]
    return getattr(importlib.import_module(module), name)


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


__all__ = [
    "ALIASES",
    "BASELINES",
    "INSTALL_HINT",
    "CategoricalParam",
    "FloatParam",
    "IntParam",
    "Param",
    "baseline_function",
    "baseline_module",
    "baseline_params",
    "canonical_name",
    "create_model",
    "default_params",
    "is_baseline",
    "is_deep_model",
    "list_models",
    "model_kind",
    "register_model",
    "sample_params",
    "search_space",
]
