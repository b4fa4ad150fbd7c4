"""The object estimate as ROS messages (nodes/estimate_msgs): a caller's estimate in a RunSkill
request, and what a started skill publishes (message + TF frame)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from builtin_interfaces.msg import Time

from grasp_nodes.core.errors import SkillError
from grasp_nodes.core.perception import ObjectEstimate
from grasp_nodes.nodes.estimate_msgs import estimate_from_msg, estimate_msg, estimate_transform
from grasp_nodes.nodes.robot_frames import pose_from_transform

pytestmark = pytest.mark.unit
EST = ObjectEstimate((0.03, -0.02), 0.4, 0.114, 0.034, height_m=0.029)


def test_an_estimate_survives_the_message_both_ways():
    msg = estimate_msg(EST, "left/world", Time(sec=3))
    assert msg.header.frame_id == "left/world" and msg.header.stamp.sec == 3
    assert msg.centroid.z == pytest.approx(0.0145)  # half the height above the table (z = 0)
    back = estimate_from_msg(msg)
    assert (back.centroid_xy, back.major_axis_yaw, back.major_axis_length_m,
            back.minor_axis_length_m, back.height_m) == (
        EST.centroid_xy, EST.major_axis_yaw, EST.major_axis_length_m, EST.minor_axis_length_m,
        EST.height_m)


def test_the_frame_sits_on_the_centroid_with_x_along_the_major_axis():
    pose = pose_from_transform(estimate_transform(EST, "world", "object_estimate", Time()))
    assert np.allclose(pose[:3, 3], [0.03, -0.02, 0.0145])
    assert np.allclose(pose[:3, 0], [math.cos(0.4), math.sin(0.4), 0.0])
    assert np.allclose(pose[:3, 2], [0.0, 0.0, 1.0])
    unknown = ObjectEstimate((0.0, 0.0), 0.0, 0.05, 0.05)  # height NaN: on the table
    assert pose_from_transform(estimate_transform(unknown, "world", "e", Time()))[2, 3] == 0.0


@pytest.mark.parametrize(("field", "value", "needle"), [
    ("centroid.x", math.nan, "must be finite"),
    ("major_axis_yaw_rad", math.inf, "must be finite"),
    ("major_axis_length_m", -0.01, "axis lengths"),
    ("minor_axis_length_m", math.nan, "axis lengths"),
    ("height_m", -0.02, "height"),
    ("height_m", math.inf, "height"),
])
def test_a_request_estimate_that_is_not_one_is_refused(field, value, needle):
    msg = estimate_msg(EST, "world", Time())
    target, _, attr = field.rpartition(".")
    setattr(getattr(msg, target) if target else msg, attr, value)
    with pytest.raises(SkillError, match=needle):
        estimate_from_msg(msg)


def test_an_unknown_height_is_accepted():
    msg = estimate_msg(EST, "world", Time())
    msg.height_m = math.nan
    assert math.isnan(estimate_from_msg(msg).height_m)
