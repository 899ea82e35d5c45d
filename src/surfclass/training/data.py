"""From a prepared dataset to scaled window sets for one feature set, split and window length."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from sklearn.preprocessing import StandardScaler

from surfclass.datasets.definition import FeatureSet
from surfclass.datasets.store import PreparedDataset, View
from surfclass.errors import ConfigError
from surfclass.splits import Split, SplitConfig, get_split
from surfclass.splits.scaling import fit_scaler, scale
from surfclass.windows import ResampledWindows, Windows, WindowSet


@dataclass
class ScaledData:
    """One feature set of a view, standardised with the rows of one split role only."""

    prepared: PreparedDataset
    view: View
    features: FeatureSet
    split: Split
    scaler: StandardScaler
    data: np.ndarray

    def windows(self, role: str, seq_len: int, stride: int = 1, resample: bool = False) -> Windows:
        """The windows of a role, every `stride`-th one (from a fresh random phase at each shuffled pass
        with `resample`); a ConfigError when its chunks are all shorter than the window."""
        segments = self.split.segments(role)
        if resample and stride > 1:
            windows = ResampledWindows(self.data, self.view.labels, segments, seq_len, stride)
        else:
            windows = WindowSet(self.data, self.view.labels, segments, seq_len, stride)
        if len(windows) == 0:
            raise ConfigError(
                f"no {role} windows of {seq_len} rows in {self.prepared.name}/{self.view.name}: its chunks are "
                f"shorter than the window; use longer chunks (--chunk-seconds) or a shorter --seq-len"
            )
        return windows

    def with_split(self, split_config: SplitConfig) -> ScaledData:
        """The same scaled data (shared, not copied) with the roles of another split of the view."""
        return replace(self, split=get_split(self.prepared, self.view.name, split_config))


def scaled_data(
    prepared: PreparedDataset, feature_set: str, split_config: SplitConfig, fit_role: str | tuple[str, ...] = "train"
) -> ScaledData:
    """The feature set's columns of its view, scaled with a StandardScaler fitted on the rows of `fit_role`
    (or of several roles together)."""
    view, features = prepared.feature_view(feature_set)
    split = get_split(prepared, view.name, split_config)
    raw = view.array(features.columns)
    roles = (fit_role,) if isinstance(fit_role, str) else fit_role
    rows = split.rows(roles[0]) if len(roles) == 1 else np.sort(np.concatenate([split.rows(r) for r in roles]))
    scaler = fit_scaler(raw, rows)
    return ScaledData(prepared, view, features, split, scaler, scale(scaler, raw))


@dataclass
class WindowData:
    """Scaled data of one feature set and the window sets of the requested roles."""

    view: View
    features: FeatureSet
    split: Split
    scaler: StandardScaler
    seq_len: int
    windows: dict[str, Windows]


def window_data(
    prepared: PreparedDataset,
    feature_set: str,
    split_config: SplitConfig,
    seq_len: int,
    roles: tuple[str, ...] = ("train", "val", "test"),
    strides: dict[str, int] | None = None,
    resampled: tuple[str, ...] = (),
    scaled: ScaledData | None = None,
) -> WindowData:
    """Windows of `roles` over the feature set's view, standardised with the rows of the first role only
    (or by `scaled`, already scaled data of the view whose split is replaced by `split_config`).

    `strides` keeps every n-th window of a role (default: every window); the roles in `resampled` draw
    a fresh phase of that stride at each shuffled pass (see `ResampledWindows`).
    """
    if scaled is None:
        scaled = scaled_data(prepared, feature_set, split_config, fit_role=roles[0])
    else:
        scaled = scaled.with_split(split_config)
    strides = strides or {}
    windows = {role: scaled.windows(role, seq_len, strides.get(role, 1), role in resampled) for role in roles}
    return WindowData(scaled.view, scaled.features, scaled.split, scaled.scaler, seq_len, windows)
