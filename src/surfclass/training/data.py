"""From a prepared dataset to scaled window sets for one feature set, split and window length."""

from __future__ import annotations

from dataclasses import dataclass

from sklearn.preprocessing import StandardScaler

from surfclass.datasets.definition import FeatureSet
from surfclass.datasets.store import PreparedDataset, View
from surfclass.errors import ConfigError
from surfclass.splits import Split, SplitConfig, get_split
from surfclass.splits.scaling import fit_scaler, scale
from surfclass.windows import WindowSet


@dataclass
class WindowData:
    """Scaled data of one feature set and the window sets of the requested roles."""

    view: View
    features: FeatureSet
    split: Split
    scaler: StandardScaler
    seq_len: int
    windows: dict[str, WindowSet]


def window_data(
    prepared: PreparedDataset,
    feature_set: str,
    split_config: SplitConfig,
    seq_len: int,
    roles: tuple[str, ...] = ("train", "val", "test"),
    strides: dict[str, int] | None = None,
) -> WindowData:
    """Windows of `roles` over the feature set's view, standardised with the rows of the first role only.

    `strides` keeps every n-th window of a role (default: every window).
    """
    strides = strides or {}
    view, features = prepared.feature_view(feature_set)
    split = get_split(prepared, view.name, split_config)
    raw = view.array(features.columns)
    scaler = fit_scaler(raw, split.rows(roles[0]))
    data = scale(scaler, raw)
    windows = {
        role: WindowSet(data, view.labels, split.segments(role), seq_len, strides.get(role, 1)) for role in roles
    }
    for role, window_set in windows.items():
        if len(window_set) == 0:
            raise ConfigError(
                f"no {role} windows of {seq_len} rows in {prepared.name}/{view.name}: its chunks are shorter than "
                f"the window; use longer chunks (--chunk-seconds) or a shorter --seq-len"
            )
    return WindowData(view, features, split, scaler, seq_len, windows)
