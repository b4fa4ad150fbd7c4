"""The SDM class' friction-limited payload (config/object_classes.yaml hands.sdm.payload_kg.
power.friction_grip_n) is the squeeze the simulated close measures: recomputed here on the
probe object that gave the class its (lowest) figure, and a smaller one squeezed harder."""

from __future__ import annotations

import pytest

from grasp_nodes.core.object_classes import load_object_classes
from grasp_nodes.experiments import sdm_grip_force

pytestmark = pytest.mark.integration


def test_the_class_grip_is_the_squeeze_measured_at_the_grasper_width():
    grip = load_object_classes().payloads[("sdm", "power")].friction_grip_n
    wide = sdm_grip_force.measure("cylinder:r=0.05,h=0.15,mass=0.2,mu=0.9")
    assert wide.outcome == "success" and wide.held_ticks > 50, wide
    assert wide.sum_normal_n == pytest.approx(grip, abs=0.2), wide  # a changed hand moves it
    narrow = sdm_grip_force.measure("cylinder:r=0.04,h=0.15,mass=0.2,mu=0.9")
    assert narrow.outcome == "success" and narrow.sum_normal_n > 2 * grip, narrow
