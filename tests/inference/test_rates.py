"""Raw input whose times do not match the rate a bundle was trained on is refused (batch, stream and CLI)."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

import surfclass
from surfclass.cli import app
from surfclass.errors import ConfigError
from surfclass.features.rates import median_step, rate_matches
from surfclass.inference.stream import RATE_STEPS


def test_rate_matching_is_within_a_factor_two():
    assert median_step([0.0, 0.1, 0.2, 0.4]) == pytest.approx(0.1) and median_step([1.0]) is None
    assert rate_matches(0.1, 10.0) and rate_matches(0.19, 10.0) and rate_matches(0.051, 10.0)
    assert not rate_matches(0.21, 10.0) and not rate_matches(0.049, 10.0) and not rate_matches(0.0, 10.0)
    assert rate_matches(None, 10.0)


def fast_motors(real_run, factor: float):
    """The real run's motor frame with its clock sped up `factor` times (6.5 Hz data posing as 6.5·factor Hz)."""
    motors = real_run["motors"].copy()
    motors["time"] = (motors["time"] - motors["time"].iloc[0]) / factor
    return motors


def test_batch_input_at_another_rate_is_refused_unless_asked(pro_bundle, real_run):
    predictor = surfclass.load(pro_bundle)
    expected = predictor.predict(real_run["motors"])
    assert len(predictor.predict(fast_motors(real_run, 1.9))) == len(expected)  # within the factor
    with pytest.raises(ConfigError, match=r"motors input: median time step .* \(100 Hz\), but this bundle was "):
        predictor.predict(fast_motors(real_run, 100 / 6.5))
    predictor.check_rates = False
    np.testing.assert_array_equal(predictor.predict(fast_motors(real_run, 100 / 6.5)), expected)


def test_a_stream_at_another_rate_is_refused_once_it_has_enough_steps(pro_bundle, real_run):
    predictor = surfclass.load(pro_bundle)
    motors = fast_motors(real_run, 100 / 6.5)
    rows = motors.to_dict("records")
    stream = predictor.stream()
    for row in rows[:RATE_STEPS]:  # RATE_STEPS samples give RATE_STEPS − 1 steps: not checked yet
        stream.push(row["time"], row)
    with pytest.raises(ConfigError, match=r"but this bundle was trained on 6\.5 Hz motors data"):
        stream.push(rows[RATE_STEPS]["time"], rows[RATE_STEPS])
    window = stream.window
    with pytest.raises(ConfigError, match=r"trained on 6\.5 Hz"):  # refused again: the stream is unchanged
        stream.push(rows[RATE_STEPS]["time"], rows[RATE_STEPS])
    np.testing.assert_array_equal(stream.window, window)
    predictor.check_rates = False
    unchecked = predictor.stream()
    outputs = [unchecked.push(row["time"], row) for row in rows]
    np.testing.assert_allclose(
        np.stack([o.probabilities for o in outputs if o is not None]), predictor.predict_proba(motors), atol=1e-6
    )


def test_predict_refuses_another_rate_in_one_line_and_any_rate_predicts(pro_bundle, real_run, tmp_path):
    path = tmp_path / "fast.csv"
    fast_motors(real_run, 100 / 6.5).to_csv(path, index=False)
    refused = CliRunner().invoke(app, ["predict", str(pro_bundle), "--input", str(path)])
    assert refused.exit_code == 2
    assert refused.output.count("\n") == 1 and "--any-rate" in refused.output
    accepted = CliRunner().invoke(app, ["predict", str(pro_bundle), "--input", str(path), "--any-rate"])
    assert accepted.exit_code == 0, accepted.output
    assert accepted.output.splitlines()[0].startswith("row,time,label,score,p_")


def test_a_predictor_shows_what_it_is_and_its_classes_in_probability_order(pro_bundle):
    predictor = surfclass.load(pro_bundle)
    assert list(predictor.classes_) == predictor.classes and predictor.classes_.dtype.kind == "U"
    text = repr(predictor)
    assert text.startswith("Predictor(model='cnn', dataset='borealtc', features='set_3', seq_len=8, classes=[")
    assert str(pro_bundle) in text
