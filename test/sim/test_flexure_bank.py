"""The flexure sensor bank samples all its units in one vectorised pass (issue #17); that equals
sampling every unit on its own: same volts, same noise streams."""

import numpy as np
import pytest

from grasp_nodes.core.flexure_kinematics import deformation_from_segments
from sim_bridge.sensors.flexure_units import FlexureSensorBank

pytestmark = pytest.mark.unit
SEEDS = {f"joint{i}": 200 + i for i in range(4)}


@pytest.mark.parametrize("sensor_type", ["phototransistor", "fibre"])
def test_bank_equals_unit_by_unit_sampling(sensor_type):
    bank = FlexureSensorBank(sensor_type, SEEDS, 1000.0, np.random.default_rng(3))
    twin = FlexureSensorBank(sensor_type, SEEDS, 1000.0, np.random.default_rng(3))
    rng = np.random.default_rng(1)
    for _ in range(300):
        theta = rng.uniform(-0.3, 0.9, (4, 3)) * np.array([1.0, 0.2, 0.3])
        x = deformation_from_segments(theta[:, None, :]) if sensor_type == "fibre" else theta
        one_by_one = np.concatenate([u.sample(x[i]) for i, u in enumerate(twin.units)])
        assert np.array_equal(bank.sample(theta), one_by_one)
    assert len(bank.channels) == 4 * bank.units[0].n_channels


def test_bank_rejects_non_finite_angles():
    from grasp_nodes.core.errors import ConfigError

    bank = FlexureSensorBank("phototransistor", SEEDS, 1000.0, np.random.default_rng(3))
    with pytest.raises(ConfigError):
        bank.sample(np.full((4, 3), np.nan))
