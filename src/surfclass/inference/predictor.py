"""The runtime-independent part of a predictor: feature windows, raw-channel frames and streams.

Two ways in:

- feature windows, (batch, seq_len, features) of the bundle's columns, already derived and unscaled:
  `predict_windows` / `predict_windows_proba` (also `predict` / `predict_proba` given a plain array);
- raw channels, one frame per input stream (a DataFrame, a structured array, or a 2-D array with
  `columns=`): `predict` / `predict_proba` / `predict_table`, which derive the bundle's features
  (`surfclass.inference.features`) and classify the windows ending at every `hop`-th row from
  row seq_len − 1 on; `stream(hop)` does the same one sample at a time.

Subclasses supply `_probabilities`, the model run (PyTorch in `surfclass.inference.bundle`,
onnxruntime in `surfclass.inference.onnx`), and `_scored` where the bundle rejects with a score of its own
(the Mahalanobis score) rather than the top probability.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from surfclass.errors import ConfigError
from surfclass.inference.features import TIME, FeatureFrame, InputPlan, compute_features, input_plan
from surfclass.inference.smoothing import make_smoother, smooth_sequence
from surfclass.io import replacing
from surfclass.models import MAX_PROBABILITY

if TYPE_CHECKING:
    from surfclass.inference.stream import StreamingPredictor

#: windows per model call in batch prediction
BATCH_SIZE = 4096
#: the label of a rejected window (its score, by default its top class probability, below the bundle's threshold)
UNKNOWN = "unknown"


class BasePredictor:
    """Classifies windows of a bundle's features, or raw channels from which it derives them."""

    def __init__(self, meta: dict[str, Any], path: Path | None = None) -> None:
        self.meta = meta
        self.path = path
        #: refuse raw input (batch or stream) whose times do not match each stream's trained rate
        #: (within a factor `RATE_FACTOR`); set False to predict on such data anyway
        self.check_rates = True
        #: windows whose score (`rejection_score`) is below this are `unknown` when rejecting (bundle.json's
        #: `rejection.threshold`, chosen on held-out windows; None for bundles without one); may be changed
        self.threshold: float | None = meta.get("rejection", {}).get("threshold")
        #: what rejection compares with the threshold: `max_probability` (the top calibrated class probability)
        #: or `mahalanobis` (minus the penultimate layer's distance to the nearest class mean)
        self.rejection_score: str = meta.get("rejection", {}).get("score", MAX_PROBABILITY)
        #: bundle.json's calibration temperature, which the model's logits (a baseline's: the logarithms of its
        #: probabilities) are divided by (1: none; ensembles keep 1, bundles written before calibration have none)
        self.temperature = float(meta["model"].get("temperature", 1.0))

    def __repr__(self) -> str:
        model = self.meta["model"]
        members = model.get("ensemble", {}).get("members")
        return (
            f"{type(self).__name__}(model={model['name']!r}{f', members={members}' if members else ''}, "
            f"dataset={self.meta['dataset']!r}, features={self.meta['features']['name']!r}, "
            f"seq_len={self.seq_len}, classes={self.classes}, path={str(self.path) if self.path else None!r})"
        )

    @property
    def classes(self) -> list[str]:
        return list(self.meta["classes"])

    @property
    def classes_(self) -> NDArray:
        """The class names as an array, in the order of the probability columns (scikit-learn's convention)."""
        return np.asarray(self.classes)

    @property
    def feature_names(self) -> list[str]:
        return list(self.meta["features"]["columns"])

    @property
    def seq_len(self) -> int:
        return int(self.meta["seq_len"])

    @property
    def rate(self) -> float:
        return float(self.meta["view"]["rate"])

    @cached_property
    def inputs(self) -> InputPlan:
        """The raw input streams, their channels and the derived features (see `surfclass.inference.features`)."""
        return input_plan(self.meta)

    def _probabilities(self, windows: NDArray) -> NDArray:
        """Class probabilities (batch, classes) of float32 raw feature windows (batch, seq_len, features)."""
        raise NotImplementedError

    def _scored(self, windows: NDArray) -> tuple[NDArray, NDArray]:
        """Class probabilities and the rejection score (batch,) of float32 raw feature windows."""
        probabilities = self._probabilities(windows)
        return probabilities, probabilities.max(axis=1)

    # --- feature windows --------------------------------------------------------------------------------------

    def _check(self, windows: Any) -> NDArray:
        windows = np.asarray(windows)
        if windows.ndim == 2:
            windows = windows[None]
        expected = (self.seq_len, len(self.feature_names))
        if windows.ndim != 3 or windows.shape[1:] != expected:
            raise ConfigError(
                f"windows must have shape (batch, {expected[0]}, {expected[1]}) — seq_len × the bundle's columns "
                f"{', '.join(self.feature_names)}; got {windows.shape}"
            )
        if not np.issubdtype(windows.dtype, np.floating):
            raise ConfigError(f"windows must be floating point, got dtype {windows.dtype}")
        return windows

    def predict_windows_proba(self, windows: NDArray, batch_size: int = BATCH_SIZE) -> NDArray:
        """Class probabilities (batch, classes) of unscaled feature windows (batch, seq_len, features) or one window."""
        return self.predict_windows_scored(windows, batch_size)[0]

    def predict_windows_scored(self, windows: NDArray, batch_size: int = BATCH_SIZE) -> tuple[NDArray, NDArray]:
        """Class probabilities (batch, classes) and rejection scores (batch,) of unscaled feature windows."""
        windows = self._check(windows)
        out = [
            self._scored(np.ascontiguousarray(windows[begin : begin + batch_size], dtype=np.float32))
            for begin in range(0, len(windows), batch_size)
        ]
        if not out:
            return np.empty((0, len(self.classes)), dtype=np.float32), np.empty(0, dtype=np.float32)
        return np.concatenate([p for p, _ in out]), np.concatenate([s for _, s in out])

    def predict_windows(self, windows: NDArray, reject: bool = False) -> NDArray:
        """Class names of unscaled feature windows (`unknown` below the threshold with `reject`)."""
        probabilities, scores = self.predict_windows_scored(windows)
        return self.labels(probabilities, reject, scores=scores)

    def labels(self, probabilities: NDArray, reject: bool = False, *, scores: NDArray | None = None) -> NDArray:
        """The class name of each row of probabilities; with `reject`, `unknown` where the window's score
        (`scores`; for a bundle that rejects with the top probability, by default that of `probabilities`) is
        below `threshold`."""
        labels = np.asarray(self.classes, dtype=object)[probabilities.argmax(axis=1)]
        if reject:
            if scores is None and self.rejection_score != MAX_PROBABILITY:
                raise ConfigError(
                    f"this bundle rejects with the {self.rejection_score} score: give the windows' scores"
                )
            scores = probabilities.max(axis=1) if scores is None else scores
            labels[scores < self.rejection_threshold()] = UNKNOWN
        return labels

    def rejection_threshold(self) -> float:
        """`threshold`, or a ConfigError when there is none to reject with."""
        if self.threshold is None:
            raise ConfigError(
                f"{self.path or 'this bundle'} has no rejection threshold (trained by an older surfclass): give "
                "one (predictor.threshold, --threshold) or predict without rejection"
            )
        return self.threshold

    # --- raw channels -------------------------------------------------------------------------------------------

    def features(
        self, data: Any = None, /, *, columns: Sequence[str] | Mapping[str, Sequence[str]] | None = None, **streams: Any
    ) -> FeatureFrame:
        """The bundle's feature channels computed from raw input: one frame, or one per stream by name.

        A single-stream bundle takes `data`; a multi-stream one (e.g. BorealTC `imu` view) takes each
        stream by keyword (`imu=..., motors=...`) or `data` as a mapping {stream: frame}. `columns`
        names the columns of plain 2-D arrays: a list for `data`, or a mapping {stream: list}.
        """
        plan = self.inputs
        if isinstance(data, Mapping):
            if streams:
                raise ConfigError("give the streams either as a mapping or as keywords, not both")
            streams = dict(data)
        elif data is not None:
            if streams or len(plan.sources) > 1:
                raise ConfigError(
                    f"this bundle reads {plan.describe()}: pass each stream by name, e.g. "
                    f"{', '.join(f'{s.name}=...' for s in plan.sources)}"
                )
            streams = {plan.clock.name: data}
        if columns is None:
            named: dict[str, Sequence[str]] = {}
        elif isinstance(columns, Mapping):
            named = dict(columns)
        else:
            if len(plan.sources) > 1:
                raise ConfigError("with several streams, columns= must map each stream name to its column names")
            named = {plan.clock.name: columns}
        return compute_features(plan, streams, named, check_rates=self.check_rates)

    def _frame_windows(self, frame: FeatureFrame, hop: int) -> tuple[NDArray, NDArray]:
        """The windows (n, seq_len, features) ending at rows seq_len−1, seq_len−1+hop, … and those rows.

        The windows are a strided view of the feature rows (no copy); batches are copied as they are classified.
        """
        if not (isinstance(hop, int | np.integer) and hop >= 1):
            raise ConfigError(f"hop must be an integer >= 1, got {hop!r}")
        length = len(frame.values)
        if length < self.seq_len:
            empty = np.empty((0, self.seq_len, frame.values.shape[1]), dtype=np.float32)
            return empty, np.empty(0, dtype=np.int64)
        windows = np.lib.stride_tricks.sliding_window_view(frame.values, self.seq_len, axis=0)[::hop]
        return windows.transpose(0, 2, 1), np.arange(self.seq_len - 1, length, hop)

    def _is_windows(self, data: Any, columns: Any, streams: dict[str, Any]) -> bool:
        return isinstance(data, np.ndarray) and data.dtype.names is None and columns is None and not streams

    def predict_proba(
        self,
        data: Any = None,
        /,
        *,
        columns: Sequence[str] | Mapping[str, Sequence[str]] | None = None,
        hop: int = 1,
        **streams: Any,
    ) -> NDArray:
        """Class probabilities (windows, classes) of raw input (see `features`); a plain array is feature windows."""
        return self.predict_windows_proba(self._input_windows(data, columns, hop, streams))

    def _input_windows(self, data: Any, columns: Any, hop: int, streams: dict[str, Any]) -> NDArray:
        """Feature windows given as such, or those of raw input every `hop` rows (see `predict_proba`)."""
        if self._is_windows(data, columns, streams):
            return data
        return self._frame_windows(self.features(data, columns=columns, **streams), hop)[0]

    def predict(
        self,
        data: Any = None,
        /,
        *,
        columns: Sequence[str] | Mapping[str, Sequence[str]] | None = None,
        hop: int = 1,
        reject: bool = False,
        smoothing: str | None = None,
        **streams: Any,
    ) -> NDArray:
        """Class names per window of raw input (see `features`; a plain array is feature windows), smoothed over
        consecutive windows with `smoothing` (`surfclass.inference.smoothing`), `unknown` where rejected."""
        probabilities, scores = self.predict_windows_scored(self._input_windows(data, columns, hop, streams))
        probabilities, scores = self.rejected_on(self.smoothed(probabilities, hop, smoothing), scores)
        return self.labels(probabilities, reject, scores=scores)

    def rejected_on(self, probabilities: NDArray, scores: NDArray) -> tuple[NDArray, NDArray]:
        """(probabilities, the scores rejection compares with the threshold): the top probability of (possibly
        smoothed) `probabilities` for a bundle that rejects with it, else each window's own `scores`."""
        return probabilities, probabilities.max(axis=1) if self.rejection_score == MAX_PROBABILITY else scores

    def smoothed(self, probabilities: NDArray, hop: int, smoothing: str | None) -> NDArray:
        """Probabilities of consecutive windows `hop` rows apart, through the filter `smoothing` names (if any)."""
        smoother = make_smoother(smoothing, hop / self.rate, len(self.classes))
        return probabilities if smoother is None else smooth_sequence(probabilities, smoother)

    def predict_table(
        self,
        data: Any = None,
        /,
        *,
        columns: Sequence[str] | Mapping[str, Sequence[str]] | None = None,
        hop: int = 1,
        reject: bool = False,
        smoothing: str | None = None,
        **streams: Any,
    ) -> pd.DataFrame:
        """One row per window of raw input: `row` and `time` of its last row, `label`, `score` (what rejection
        compares with `threshold`: the top class probability, or the window's Mahalanobis score for a bundle that
        rejects with it) and `p_<class>` columns.

        `row` indexes the clock stream's input; `time` is left out when that input had no time column. With
        `smoothing`, the probabilities (and so the label, and the top-probability score) are those of the filter
        over the rows.
        """
        frame = self.features(data, columns=columns, **streams)
        windows, ends = self._frame_windows(frame, hop)
        probabilities, scores = self.predict_windows_scored(windows)
        probabilities, scores = self.rejected_on(self.smoothed(probabilities, hop, smoothing), scores)
        table = {"row": frame.rows[ends]}
        if frame.time is not None:
            table[TIME] = frame.time[ends]
        table["label"] = self.labels(probabilities, reject, scores=scores)
        table["score"] = scores
        table.update({f"p_{name}": probabilities[:, k] for k, name in enumerate(self.classes)})
        return pd.DataFrame(table)

    def stream(
        self, hop: int = 1, delay: float = 0.0, reject: bool = False, smoothing: str | None = None
    ) -> StreamingPredictor:
        """A streaming predictor: push raw samples one at a time, get a prediction every `hop` rows.

        `delay` (s): how long a clock-stream sample may wait for the other streams to reach its time
        (`math.inf`: any order of the streams; see `surfclass.inference.stream`). `smoothing` filters the
        probabilities over the predictions (`surfclass.inference.smoothing`); `reject` labels a prediction
        `unknown` when its score (`rejection_score`) is below `threshold`.
        """
        from surfclass.inference.stream import StreamingPredictor

        return StreamingPredictor(self, hop=hop, delay=delay, reject=reject, smoothing=smoothing)


def write_csv_atomic(table: pd.DataFrame, path: Path) -> None:
    """Write a table as CSV to a temporary file beside `path`, then rename it into place."""
    with replacing(path) as tmp:
        table.to_csv(tmp, index=False)


def read_csv_input(path: Path) -> pd.DataFrame:
    """A CSV file of raw channels as a DataFrame; a ConfigError when it cannot be read."""
    try:
        return pd.read_csv(path)
    except (OSError, ValueError) as exc:  # missing file, unreadable or malformed CSV (pandas' errors are ValueErrors)
        raise ConfigError(f"cannot read {path}: {exc}") from None
