"""MiniRocket: short windows padded to its 9 taps, and a saved model restored to identical features and scores."""

import os
import subprocess
import sys

import numba
import numpy as np
import pytest
from safetensors.numpy import load_file

from surfclass.baselines import minirocket
from surfclass.errors import ConfigError
from surfclass.windows import WindowSet


def test_short_windows_are_zero_padded_at_their_start():
    windows = np.arange(2 * 8 * 3, dtype=np.float32).reshape(2, 8, 3)
    first = minirocket.channels_first(windows)
    assert first.shape == (2, 3, 9) and first.dtype == np.float32
    np.testing.assert_array_equal(first[:, :, 0], 0.0)
    np.testing.assert_array_equal(first[:, :, 1:], windows.transpose(0, 2, 1))
    assert minirocket.channels_first(np.zeros((1, 12, 2))).shape == (1, 2, 12)


def test_saved_model_restores_aeons_parameters_and_scores(tmp_path):
    rng = np.random.default_rng(0)
    data = rng.normal(size=(3000, 4)).astype(np.float32)
    labels = np.repeat(np.arange(3), 1000)
    data[labels == 1, 0] += 1.0
    data[labels == 2, 1] -= 1.0
    train = WindowSet(data, labels, np.array([[0, 1000], [1000, 2000], [2000, 3000]]), seq_len=16, stride=5)
    params = {**minirocket.DEFAULT_PARAMS, "n_kernels": 840}
    model = minirocket.fit(train, train, ["a", "b", "c", "d"], 3, params, seed=1, threads=1)
    state = model.save(tmp_path)
    tensors = load_file(str(tmp_path / state["file"]))
    for name, fitted in zip(minirocket.PARAMETERS, model.transform.parameters, strict=True):
        np.testing.assert_array_equal(tensors[f"minirocket.{name}"], fitted)
        assert tensors[f"minirocket.{name}"].dtype == fitted.dtype
    restored = minirocket.load(tmp_path, {"params": params, "state": state})
    x, y = train.gather(np.arange(len(train)))
    np.testing.assert_array_equal(restored.features(x), model.features(x))
    probabilities = restored.probabilities(x)
    np.testing.assert_array_equal(probabilities, model.probabilities(x))
    np.testing.assert_allclose(probabilities.sum(axis=1), 1.0, rtol=1e-6)
    assert model.summary()["features"] == 840 and (probabilities.argmax(axis=1) == y).mean() > 0.9
    assert set(state) == {"file", "alpha", "input_shape"} and state["input_shape"] == [4, 16]
    with pytest.raises(ValueError, match="number of channels"):
        restored.features(x[:, :, :3])
    for shape in ([4, 10**9], [10**6, 16], [4], "4x16", [4.0, 16]):  # tampered: refused before any allocation
        with pytest.raises(ConfigError, match=r"bundle.json: the MiniRocket `input_shape` must be"):
            minirocket.load(tmp_path, {"params": params, "state": {**state, "input_shape": shape}})
    with pytest.raises(ConfigError, match=r"n_kernels must be a whole number in 84 … 100000, got 1000000000"):
        minirocket.load(tmp_path, {"params": {**params, "n_kernels": 10**9}, "state": state})
    del state["input_shape"]
    with pytest.raises(ConfigError, match=r"bundle.json: the MiniRocket model has no `input_shape`"):
        minirocket.load(tmp_path, {"params": params, "state": state})


def test_a_penalty_at_the_edge_of_the_grid_is_reported(capsys):
    rng = np.random.default_rng(1)
    data = rng.normal(size=(1200, 2)).astype(np.float32)
    labels = np.repeat(np.arange(2), 600)
    data[labels == 1, 0] += 2.0
    train = WindowSet(data, labels, np.array([[0, 600], [600, 1200]]), seq_len=12, stride=6)
    params = {**minirocket.DEFAULT_PARAMS, "n_kernels": 84, "alphas": [1e-3, 1e-2]}
    model = minirocket.fit(train, train, ["a", "b"], 2, params, seed=0, threads=1)
    assert model.alpha in (1e-3, 1e-2) and set(model.summary()["val_errors"]) == {"0.001", "0.01"}
    assert f"the ridge penalty {model.alpha:g} is at the edge of the grid 0.001 … 0.01" in capsys.readouterr().err


def test_minirocket_runs_on_numbas_workqueue_layer_not_openmp():
    """numba's OpenMP layer spins beside PyTorch's OpenMP threads (PyTorch training ~100x slower after a fit)."""
    rng = np.random.default_rng(2)
    train = WindowSet(rng.normal(size=(400, 2)).astype(np.float32), np.repeat([0, 1], 200), np.array([[0, 400]]), 12)
    params = {**minirocket.DEFAULT_PARAMS, "n_kernels": 84, "alphas": [1.0]}
    minirocket.fit(train, train, ["a", "b"], 2, params, seed=0, threads=2)
    assert numba.threading_layer() == minirocket.NUMBA_THREADING_LAYER == "workqueue"
    assert minirocket.use_numba_threading_layer() == "workqueue"  # once started, the layer in use


@pytest.mark.parametrize(
    ("environment", "layer"),
    [({"NUMBA_THREADING_LAYER": "omp"}, "omp"), ({"NUMBA_THREADING_LAYER_PRIORITY": "omp tbb workqueue"}, "default")],
)
def test_a_threading_layer_the_user_chose_is_kept(environment, layer):
    code = "import numba, surfclass.baselines.minirocket; print(numba.config.THREADING_LAYER)"
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_THREADING_LAYER")}
    result = subprocess.run([sys.executable, "-c", code], env={**env, **environment}, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == layer
