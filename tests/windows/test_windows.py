"""Windows: identical to a plain Python loop on real data and on edge cases; resampled phases."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surfclass.bench.windows import frame_windows, iterate_naive, naive_windows
from surfclass.errors import ConfigError
from surfclass.splits import SplitConfig, make_split
from surfclass.windows import ResampledWindows, WindowSet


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


def test_the_benchmarks_dataframe_windows_equal_the_naive_loop(borealtc):
    import pandas as pd

    view, spec = borealtc.feature_view("set_6")
    data = view.array(spec.columns)
    segments = make_split(borealtc, "imu", SplitConfig(chunk_seconds=1.0)).segments("test")[:40]
    frame = pd.DataFrame(data.astype(np.float64), columns=spec.columns)
    x, y = frame_windows(frame, view.labels, segments, 80)
    x_ref, y_ref = naive_windows(data, view.labels, segments, 80)
    assert x.dtype == np.float64 and x.shape == x_ref.shape and len(x) > 0
    np.testing.assert_array_equal(x.astype(np.float32), x_ref)
    np.testing.assert_array_equal(y, y_ref)
    assert iterate_naive(frame, view.labels, segments, 80, batch_size=64, seed=0) == len(x)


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
def test_window_starts_and_segments_match_the_loop(lengths, seq_len, stride):
    bounds = np.cumsum([0, *lengths])
    segments = np.stack([bounds[:-1], bounds[1:]], axis=1)
    windows = WindowSet(np.zeros((bounds[-1], 1), np.float32), np.zeros(bounds[-1]), segments, seq_len, stride)
    assert windows.starts.tolist() == loop_windows(segments, seq_len, stride)
    # each window's segment: the one whose loop gave it
    expected = [i for i, segment in enumerate(segments) for _ in loop_windows([segment], seq_len, stride)]
    assert windows.segment.tolist() == expected


def phased_loop(segments, seq_len, stride, phases):
    """Reference: the strided windows of each segment, starting `phase` rows after its start."""
    return [
        s
        for (start, stop), phase in zip(segments, phases, strict=True)
        for s in loop_windows([(start + phase, stop)], seq_len, stride)
    ]


def batch_starts(data, x):
    """Start row of each window of a batch, found by its first row (data rows are unique)."""
    return (x[:, 0, 0] / data.shape[1]).astype(int).tolist()


@settings(max_examples=150, deadline=None)
@given(
    st.lists(st.integers(0, 40), min_size=1, max_size=6),
    st.integers(1, 10),
    st.integers(2, 6),
    st.integers(0, 1000),
)
def test_resampled_windows_match_the_phased_loop(lengths, seq_len, stride, seed):
    bounds = np.cumsum([0, *lengths])
    segments = np.stack([bounds[:-1], bounds[1:]], axis=1)
    data = np.arange(bounds[-1] * 2, dtype=np.float32).reshape(-1, 2)
    labels = np.arange(bounds[-1]) % 4
    windows = ResampledWindows(data, labels, segments, seq_len, stride)
    fixed = loop_windows(segments, seq_len, stride)
    # without shuffling: phase 0, the fixed strided windows, in order
    assert len(windows) == len(fixed)
    assert [s for x, _ in windows.batches(3) for s in batch_starts(data, x)] == fixed
    assert windows.labels.tolist() == [labels[s + seq_len - 1] for s in fixed]
    # a shuffled pass: one seeded phase per segment, then a seeded order
    rng = np.random.default_rng(seed)
    phased = phased_loop(segments, seq_len, stride, rng.integers(0, stride, len(segments)))
    expected = [phased[i] for i in rng.permutation(len(phased))]
    batches = list(windows.batches(4, shuffle=True, seed=seed))
    assert [s for x, _ in batches for s in batch_starts(data, x)] == expected
    assert [int(v) for _, y in batches for v in y] == [labels[s + seq_len - 1] for s in expected]
    assert len(fixed) - len(segments) <= len(expected) <= len(fixed)


def test_resampled_passes_reach_every_window_of_real_data(borealtc):
    view, spec = borealtc.feature_view("set_1")
    data = view.array(spec.columns)
    segments = make_split(borealtc, "pro", SplitConfig()).segments("train")
    windows = ResampledWindows(data, view.labels, segments, seq_len=11, stride=4)
    every = WindowSet(data, view.labels, segments, seq_len=11)
    assert len(windows) == len(WindowSet(data, view.labels, segments, seq_len=11, stride=4))
    seen, sizes = set(), []
    for epoch in range(40):
        picked = windows.sample(np.random.default_rng(epoch).integers(0, 4, windows.num_segments))
        seen.update(picked.tolist())
        sizes.append(len(picked))
    assert seen == set(range(len(every)))  # 40 passes of a quarter of the windows reach all of them
    assert max(sizes) <= len(windows) and min(sizes) >= len(windows) - windows.num_segments
    with pytest.raises(ConfigError, match="batch_size must be >= 1"):
        next(windows.batches(0))
