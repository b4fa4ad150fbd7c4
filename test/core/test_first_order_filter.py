"""first_order_iir equals scipy.signal.lfilter bit for bit (it replaces it to save start-up)."""

import numpy as np
import pytest
from scipy.signal import lfilter

from grasp_nodes.core.first_order_filter import LFILTER_FROM_ROWS, first_order_iir

pytestmark = pytest.mark.unit


@pytest.mark.parametrize("n", [1, 2, 10, 37, LFILTER_FROM_ROWS + 5])
def test_bit_identical_to_lfilter(n):
    rng = np.random.default_rng(n)
    for _ in range(50):
        cols = int(rng.integers(1, 6))
        x = rng.normal(size=(n, cols)) * 10 ** rng.uniform(-3, 3)
        b0, a1 = float(rng.uniform(0.0, 1.5)), -float(rng.uniform(0.0, 1.0))
        zi = rng.normal(size=(1, cols))
        want_y, want_z = lfilter([b0], [1.0, a1], x, axis=0, zi=zi)
        y, z = first_order_iir(b0, a1, x, zi)
        assert np.array_equal(y, want_y) and np.array_equal(z, want_z)


def test_one_dimensional_input_and_state():
    x = np.array([1.0, 0.0, -2.0, 0.5])
    want_y, want_z = lfilter([0.3], [1.0, -0.7], x, zi=[0.2])
    y, z = first_order_iir(0.3, -0.7, x, [0.2])
    assert np.array_equal(y, want_y) and np.array_equal(z, want_z)


def test_empty_inputs_keep_their_shapes():
    y, z = first_order_iir(0.3, -0.7, np.zeros((0, 3)), np.ones((1, 3)))
    assert y.shape == (0, 3) and np.array_equal(z, np.ones((1, 3)))
    y, z = first_order_iir(0.3, -0.7, np.zeros((4, 0)), np.zeros((1, 0)))
    assert y.shape == (4, 0) and z.shape == (1, 0)
