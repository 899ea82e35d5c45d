import numpy as np
import pytest

from surfclass.features.align import align, linear, sample_points, uniform_grid, zero_order_hold


def test_zero_order_hold_is_causal():
    source_time = np.array([0.0, 1.0, 2.0])
    values = np.array([[10.0], [20.0], [30.0]])
    target = np.array([0.0, 0.5, 0.999, 1.0, 1.5, 2.0, 5.0])
    np.testing.assert_array_equal(zero_order_hold(source_time, values, target)[:, 0], [10, 10, 10, 20, 20, 30, 30])


def test_linear_holds_end_values():
    out = linear(np.array([0.0, 1.0]), np.array([[0.0], [2.0]]), np.array([-1.0, 0.25, 2.0]))
    np.testing.assert_allclose(out[:, 0], [0.0, 0.5, 2.0])


def test_spline_passes_through_samples_and_rejects_unknown_method():
    t = np.linspace(0, 1, 8)
    values = np.stack([np.sin(t), t**2], axis=1)
    np.testing.assert_allclose(align("spline", t, values, t), values, atol=1e-12)
    with pytest.raises(ValueError, match="unknown alignment method 'cubic'"):
        align("cubic", t, values, t)


def test_sample_points_recovers_forward_filled_stream():
    time = np.array([0.0, 0.1, 0.1, 0.2, 0.3, 0.4])
    values = np.array([[1.0], [1.0], [2.0], [2.0], [3.0], [3.0]])
    t, v = sample_points(time, values)
    np.testing.assert_allclose(t, [0.0, 0.1, 0.3])
    np.testing.assert_allclose(v[:, 0], [1.0, 2.0, 3.0])


def test_uniform_grid():
    np.testing.assert_allclose(uniform_grid(0.05, 100), [0, 0.01, 0.02, 0.03, 0.04, 0.05])
    assert len(uniform_grid(0.0499, 100)) == 5
