"""Windows: identical to a plain Python loop on real data and on edge cases."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surfclass.bench.windows import naive_windows
from surfclass.errors import ConfigError
from surfclass.splits import SplitConfig, make_split
from surfclass.windows import WindowSet, window_starts


def loop_windows(segments, seq_len, stride):
    starts = []
    for start, stop in segments:
        s = start
        while s + seq_len <= stop:
            starts.append(s)
            s += stride
    return starts


@pytest.mark.parametrize("chunk_seconds", [1.0, 10.0])
def test_real_windows_equal_the_naive_loop(borealtc, chunk_seconds):
    view, spec = borealtc.feature_view("set_6")
    data = view.array(spec.columns)
    split = make_split(borealtc, "imu", SplitConfig(chunk_seconds=chunk_seconds))
    segments = split.segments("test")
    windows = WindowSet(data, view.labels, segments, seq_len=80)
    x_ref, y_ref = naive_windows(data, view.labels, segments, 80)
    assert len(windows) == len(x_ref) > 0
    x, y = windows.gather(np.arange(len(windows)))
    np.testing.assert_array_equal(x, x_ref)
    np.testing.assert_array_equal(y, y_ref)
    # each window stays in one run, and a chunk of c rows gives c − L + 1 windows
    runs = view.run[windows.starts]
    assert (runs == view.run[windows.starts + 79]).all()
    lengths = segments[:, 1] - segments[:, 0]
    assert len(windows) == np.maximum(lengths - 80 + 1, 0).sum()


def test_shuffled_batches_cover_every_window_once(borealtc):
    view, spec = borealtc.feature_view("set_1")
    split = make_split(borealtc, "pro", SplitConfig())
    windows = WindowSet(view.array(spec.columns), view.labels, split.segments("train"), seq_len=8)
    seen_x, seen_y = [], []
    for x, y in windows.batches(1000, shuffle=True, seed=5):
        assert x.shape[1:] == (8, 4) and x.dtype == np.float32
        seen_x.append(x)
        seen_y.append(y)
    x_all, y_all = np.concatenate(seen_x), np.concatenate(seen_y)
    order = np.random.default_rng(5).permutation(len(windows))
    x_ref, y_ref = windows.gather(order)
    np.testing.assert_array_equal(x_all, x_ref)
    np.testing.assert_array_equal(y_all, y_ref)
    assert sorted(order.tolist()) == list(range(len(windows)))
    assert sum(len(x) for x, _ in windows.batches(1000, drop_last=True)) == len(windows) // 1000 * 1000


def test_edge_cases():
    data = np.arange(40, dtype=np.float32).reshape(20, 2)
    labels = np.arange(20) % 3
    # chunk shorter than L, exact fit, stride > 1 with a last partial step, touching segments
    segments = np.array([[0, 3], [3, 8], [8, 20]])
    for seq_len, stride in [(4, 1), (5, 1), (4, 3), (12, 1), (13, 1), (1, 1), (5, 7)]:
        windows = WindowSet(data, labels, segments, seq_len, stride)
        expected = loop_windows(segments, seq_len, stride)
        assert windows.starts.tolist() == expected
        for i, s in enumerate(expected):
            np.testing.assert_array_equal(windows.window(i), data[s : s + seq_len])
            assert windows.labels[i] == labels[s + seq_len - 1]
    assert len(WindowSet(data, labels, np.empty((0, 2), dtype=int), 4)) == 0
    x, y = WindowSet(data, labels, segments, 30).gather(np.array([], dtype=int))
    assert x.shape == (0, 30, 2) and y.shape == (0,)


def test_window_is_a_view_not_a_copy():
    data = np.zeros((10, 3), dtype=np.float32)
    windows = WindowSet(data, np.zeros(10), np.array([[0, 10]]), 4)
    assert np.shares_memory(windows.window(2), windows.data)


def test_bad_arguments():
    data = np.zeros((10, 3), dtype=np.float32)
    with pytest.raises(ConfigError, match="seq_len and stride must be >= 1"):
        WindowSet(data, np.zeros(10), np.array([[0, 10]]), 0)
    with pytest.raises(ConfigError, match=r"labels \(9\) and data \(10\) differ"):
        WindowSet(data, np.zeros(9), np.array([[0, 10]]), 2)
    with pytest.raises(ConfigError, match="batch_size must be >= 1"):
        next(WindowSet(data, np.zeros(10), np.array([[0, 10]]), 2).batches(0))


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.integers(0, 30), min_size=0, max_size=8),
    st.integers(1, 12),
    st.integers(1, 5),
)
def test_window_starts_match_the_loop(lengths, seq_len, stride):
    bounds = np.cumsum([0, *lengths])
    segments = np.stack([bounds[:-1], bounds[1:]], axis=1)
    assert window_starts(segments, seq_len, stride).tolist() == loop_windows(segments, seq_len, stride)
