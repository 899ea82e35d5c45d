"""MiniRocket (aeon, multivariate) features + a ridge classifier on standardised features.

As MiniRocket's authors recommend, the ~10,000 features are standardised with the training windows'
statistics and classified by a ridge classifier over a small grid of penalties (`surfclass.baselines.ridge`:
the penalty of least squared error on the validation windows). The ridge gives scores, not
probabilities: the predicted probabilities are the softmax of its decision function. The fitted
MiniRocket arrays (channel combinations, dilations, features per dilation, biases), the feature
statistics and the ridge coefficients are stored in model.safetensors.

aeon runs MiniRocket through numba. numba's OpenMP threading layer spin-waits beside PyTorch's own
OpenMP threads and left PyTorch training up to 100x slower in the same process, so this module, the
only one that imports aeon, selects numba's `workqueue` layer before numba starts its threads
(`use_numba_threading_layer`), unless the user chose a layer.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray
from safetensors.numpy import load_file, save_file
from scipy.special import softmax
from sklearn.preprocessing import StandardScaler
from threadpoolctl import threadpool_limits

from surfclass.baselines.base import window_features
from surfclass.baselines.ridge import fit_ridge
from surfclass.errors import ConfigError
from surfclass.inference.meta import BUNDLE_FILE, MAX_SEQ_LEN
from surfclass.inference.predictor import BATCH_SIZE
from surfclass.io import replacing
from surfclass.progress import STDERR
from surfclass.windows import WindowSet

#: numba's threading layer for MiniRocket: it does not spin beside PyTorch's OpenMP threads
NUMBA_THREADING_LAYER = "workqueue"


def use_numba_threading_layer() -> str:
    """Select `NUMBA_THREADING_LAYER` for numba unless the user chose a layer (NUMBA_THREADING_LAYER or
    NUMBA_THREADING_LAYER_PRIORITY in the environment, or `numba.config.THREADING_LAYER` set in code).

    Returns the layer numba will use (or already uses, once its threads are started: then it cannot change).
    """
    try:
        return numba.threading_layer()
    except ValueError:  # not started yet: the layer can still be chosen
        pass
    user_chose = numba.config.THREADING_LAYER != "default" or any(
        name in os.environ for name in ("NUMBA_THREADING_LAYER", "NUMBA_THREADING_LAYER_PRIORITY")
    )
    if not user_chose:
        numba.config.THREADING_LAYER = NUMBA_THREADING_LAYER
    return numba.config.THREADING_LAYER


use_numba_threading_layer()
from aeon.transformations.collection.convolution_based import MiniRocket  # noqa: E402  (after the layer is set)

WEIGHTS_FILE = "model.safetensors"
#: MiniRocket's kernels have 9 taps: shorter windows are zero-padded at their start (zero is the training mean)
MIN_LENGTH = 9
#: names of the arrays of aeon's fitted `MiniRocket.parameters`, in its order
PARAMETERS = ("n_channels_per_combination", "channel_indices", "dilations", "n_features_per_dilation", "biases")
DEFAULT_PARAMS: dict[str, Any] = {
    "n_kernels": 10_000,
    "max_dilations_per_kernel": 32,
    #: 10⁻³ … 10⁶ in half decades: on ~10,000 standardised features the validation error often falls up to 10³
    "alphas": np.logspace(-3, 6, 19).tolist(),
}


def channels_first(windows: NDArray) -> NDArray:
    """(batch, seq_len, channels) windows as aeon's (batch, channels, time), at least MIN_LENGTH long."""
    x = np.ascontiguousarray(np.asarray(windows, dtype=np.float32).transpose(0, 2, 1))
    pad = MIN_LENGTH - x.shape[2]
    return np.pad(x, ((0, 0), (0, 0), (pad, 0))) if pad > 0 else x


class MiniRocketModel:
    """A fitted MiniRocket transform, its feature statistics and the ridge classifier over them."""

    def __init__(
        self, transform: MiniRocket, arrays: dict[str, NDArray], alpha: float, val_errors: dict[float, float]
    ) -> None:
        self.transform = transform
        #: feature_mean, feature_scale, coef (classes or 1, features), intercept
        self.arrays = arrays
        self.alpha = alpha
        #: validation squared error of the ridge per penalty tried (empty for a loaded model)
        self.val_errors = val_errors

    def features(self, windows: NDArray) -> NDArray:
        """Standardised MiniRocket features (batch, features) of scaled windows."""
        raw = self.transform.transform(channels_first(windows))
        return (raw - self.arrays["feature_mean"]) / self.arrays["feature_scale"]

    def probabilities(self, windows: NDArray) -> NDArray:
        """Softmax of the ridge decision function (not calibrated probabilities) of scaled windows."""
        scores = self.features(windows) @ self.arrays["coef"].T + self.arrays["intercept"]
        if scores.shape[1] == 1:  # two classes: one score, positive for the second
            scores = np.hstack([-scores, scores])
        return softmax(scores, axis=1)

    def save(self, run_dir: Path) -> dict[str, Any]:
        """Write the MiniRocket parameters and the ridge arrays as safetensors; the state for bundle.json."""
        tensors = {f"minirocket.{name}": np.ascontiguousarray(a) for name, a in self._parameters().items()}
        tensors.update({f"ridge.{name}": np.ascontiguousarray(a) for name, a in self.arrays.items()})
        with replacing(run_dir / WEIGHTS_FILE) as tmp:
            save_file(tensors, str(tmp))
        return {
            "file": WEIGHTS_FILE,
            "alpha": self.alpha,
            "input_shape": [int(self.transform.metadata_[key]) for key in ("n_channels", "n_timepoints")],
        }

    def summary(self) -> dict[str, Any]:
        """One pass over the training windows; fitted numbers: biases, feature statistics and ridge."""
        return {
            "epochs": 1,
            "best_epoch": 1,
            "stopped_early": False,
            "features": int(self.arrays["coef"].shape[1]),
            "alpha": self.alpha,
            "val_errors": {f"{alpha:g}": error for alpha, error in self.val_errors.items()},
            "parameters": int(self.transform.parameters[4].size + sum(a.size for a in self.arrays.values())),
        }

    def _parameters(self) -> dict[str, NDArray]:
        return dict(zip(PARAMETERS, self.transform.parameters, strict=True))


def _transform(params: dict[str, Any], threads: int | None, seed: int) -> MiniRocket:
    return MiniRocket(
        n_kernels=params["n_kernels"],
        max_dilations_per_kernel=params["max_dilations_per_kernel"],
        n_jobs=threads or -1,
        random_state=seed,
    )


def fit(
    train: WindowSet,
    val: WindowSet,
    columns: list[str],
    num_classes: int,
    params: dict[str, Any],
    seed: int,
    threads: int | None,
) -> MiniRocketModel:
    """Fit MiniRocket, standardise its features of the training windows and fit the ridge on them.

    MiniRocket draws each bias from one random training window per kernel and dilation: it is fitted
    on a seeded sample of at most BATCH_SIZE training windows, which bounds memory for any data size.
    The ridge penalty is the one of least squared error on the validation windows' features.
    """
    with threadpool_limits(limits=threads):
        sample = np.sort(np.random.default_rng(seed).permutation(len(train))[:BATCH_SIZE])
        transform = _transform(params, threads, seed).fit(channels_first(train.gather(sample)[0]))

        def raw_features(windows: WindowSet) -> NDArray:
            return window_features(windows, lambda x: transform.transform(channels_first(x)))

        scaler = StandardScaler(copy=False)  # a constant feature keeps scale 1
        features = scaler.fit_transform(raw_features(train))
        val_features = scaler.transform(raw_features(val))
        ridge = fit_ridge(features, train.labels, val_features, val.labels, num_classes, params["alphas"])
    if ridge.alpha in (min(params["alphas"]), max(params["alphas"])):
        STDERR.print(
            f"warning: the ridge penalty {ridge.alpha:g} is at the edge of the grid {min(params['alphas']):g}"
            f" … {max(params['alphas']):g}; a wider grid of `alphas` in --params may fit better"
        )
    arrays = {
        "feature_mean": scaler.mean_.astype(np.float32),
        "feature_scale": scaler.scale_.astype(np.float32),
        "coef": ridge.coef,
        "intercept": ridge.intercept,
    }
    return MiniRocketModel(transform, arrays, ridge.alpha, ridge.val_errors)


#: the largest MiniRocket a bundle may describe: input channels and kernels (aeon's default is 10,000)
MAX_CHANNELS = 1_000
MAX_KERNELS = 100_000


def load(run_dir: Path, model: dict[str, Any]) -> MiniRocketModel:
    """The model saved by `MiniRocketModel.save`.

    aeon's MiniRocket is fitted on one zero series of the saved input shape, which sets its state and
    input checks through its public API, and then takes the saved fitted parameters.
    """
    state = model["state"]
    if "input_shape" not in state:
        raise ConfigError(
            f"{run_dir / BUNDLE_FILE}: the MiniRocket model has no `input_shape`: it was written by an older"
            " surfclass; fit it again"
        )
    shape, kernels = state["input_shape"], model["params"].get("n_kernels")
    sane_shape = isinstance(shape, list) and len(shape) == 2 and all(type(n) is int for n in shape)
    if not (sane_shape and 1 <= shape[0] <= MAX_CHANNELS and 9 <= shape[1] <= MAX_SEQ_LEN):
        raise ConfigError(
            f"{run_dir / BUNDLE_FILE}: the MiniRocket `input_shape` must be [channels ≤ {MAX_CHANNELS},"
            f" 9 ≤ time points ≤ {MAX_SEQ_LEN}], got {shape!r}"
        )
    if type(kernels) is not int or not 84 <= kernels <= MAX_KERNELS:
        raise ConfigError(
            f"{run_dir / BUNDLE_FILE}: n_kernels must be a whole number in 84 … {MAX_KERNELS}, got {kernels!r}"
        )
    tensors = load_file(str(run_dir / state["file"]))
    transform = _transform(model["params"], None, 0).fit(np.zeros((1, *shape), np.float32))
    transform.parameters = tuple(tensors[f"minirocket.{name}"] for name in PARAMETERS)
    arrays = {name: tensors[f"ridge.{name}"] for name in ("feature_mean", "feature_scale", "coef", "intercept")}
    return MiniRocketModel(transform, arrays, float(state["alpha"]), {})
