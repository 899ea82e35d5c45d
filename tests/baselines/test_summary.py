"""Summary features: the vectorised extractor against a per-window, per-channel loop, and known values."""

import numpy as np
import pytest

from surfclass.baselines.summary import QUANTILES, band_edges, feature_names, statistic_names, summary_features


def reference(window: np.ndarray, bands: list[tuple[int, int]]) -> list[float]:
    """The statistics of one window, channel by channel, from plain numpy calls on each channel."""
    out = []
    for channel in np.asarray(window, dtype=np.float64).T:
        spectrum = np.fft.rfft(channel)
        power = (spectrum.real**2 + spectrum.imag**2) / len(channel)
        out += [channel.mean(), channel.std(), channel.min(), channel.max()]
        out += [np.quantile(channel, q) for q in QUANTILES]
        out += [channel[-1], *(power[lo:hi].sum() for lo, hi in bands)]
    return out


@pytest.mark.parametrize(("seq_len", "channels"), [(8, 3), (80, 11), (7, 1)])
def test_matches_a_per_window_reference(seq_len, channels):
    windows = np.random.default_rng(seq_len).normal(size=(50, seq_len, channels)).astype(np.float32)
    bands = band_edges(seq_len, 4)
    got = summary_features(windows, bands)
    expected = np.array([reference(w, bands) for w in windows])
    assert got.shape == (50, channels * len(statistic_names(bands)))
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)


def test_known_values_of_one_window():
    window = np.array([[0.0, 1.0], [1.0, 1.0], [2.0, 1.0], [3.0, 1.0]], dtype=np.float32)  # a ramp and a constant
    bands = band_edges(4, 4)
    assert bands == [(1, 2), (2, 3)]  # two bins above DC; the empty bands are left out
    ramp, constant = summary_features(window[None], bands).reshape(2, -1)
    # rfft of 0, 1, 2, 3: 6, −2 + 2j, −2 → energies |·|² / 4 = 2 and 1
    expected = [1.5, np.sqrt(1.25), 0.0, 3.0, 0.3, 0.75, 1.5, 2.25, 2.7, 3.0, 2.0, 1.0]
    assert ramp.tolist() == pytest.approx(expected, abs=1e-15)
    assert constant.tolist() == [1.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0]


def test_band_edges_and_names():
    assert band_edges(8, 4) == [(1, 2), (2, 3), (3, 4), (4, 5)]
    assert band_edges(80, 4) == [(1, 11), (11, 21), (21, 31), (31, 41)]
    names = feature_names(["curL", "Ke1"], band_edges(8, 2))
    assert names[:4] == ["curL_mean", "curL_std", "curL_min", "curL_max"]
    assert names[4:9] == ["curL_q10", "curL_q25", "curL_q50", "curL_q75", "curL_q90"]
    assert names[9:12] == ["curL_last", "curL_band0", "curL_band1"] and names[12] == "Ke1_mean" and len(names) == 24
