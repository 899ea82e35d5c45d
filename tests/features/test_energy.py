import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from surfclass.features.energy import electrical_power, ke1, mechanical_power, motor_voltage, side_mean, yaw_rate


def test_motor_voltage_by_hand():
    # U = I·R·sign(ω) + Ke·ω
    u = motor_voltage([2.0, 2.0, 3.0], [10.0, -10.0, 0.0], resistance=0.5, back_emf=0.1)
    np.testing.assert_allclose(u, [2 * 0.5 + 1.0, -(2 * 0.5) - 1.0, 0.0])


def test_ke1_by_hand():
    currents = np.array([[2.0, 4.0]])
    voltages = np.array([[3.0, -1.0]])
    # (|3|·2 + |−1|·4) / (1.5 · (3 + 1)) = 10 / 6
    np.testing.assert_allclose(ke1(currents, voltages, no_load_current=1.5), [10 / 6])


def test_ke1_zero_over_zero_uses_equal_weight_limit():
    currents = np.array([[1.0, 3.0], [0.59, 0.59]])
    voltages = np.zeros((2, 2))
    np.testing.assert_allclose(ke1(currents, voltages, no_load_current=2.0), [1.0, 0.295])


def test_ke1_rejects_mismatched_shapes():
    with pytest.raises(ValueError, match="rows, motors"):
        ke1(np.ones((3, 2)), np.ones((3, 3)), 1.0)


@given(
    arrays(np.float64, (7, 3), elements=st.floats(0, 50)),
    arrays(np.float64, (7, 3), elements=st.floats(-30, 30)),
)
def test_ke1_is_a_weighted_mean_of_currents(currents, voltages):
    value = ke1(currents, voltages, no_load_current=1.0)
    assert np.all(np.isfinite(value))
    assert np.all(value >= currents.min(axis=1) - 1e-9)
    assert np.all(value <= currents.max(axis=1) + 1e-9)


def test_powers_side_mean_and_yaw_rate():
    np.testing.assert_allclose(electrical_power([-2.0], [3.0]), [6.0])
    np.testing.assert_allclose(mechanical_power([0.5, 0.2], [4.0, 5.0]), [2.0, 1.0])
    values = np.array([[1.0, 2.0, 3.0, 4.0]])
    np.testing.assert_allclose(side_mean(values, [0, 3]), [2.5])
    np.testing.assert_allclose(yaw_rate([0.2], [0.6], track=0.8), [0.5])
