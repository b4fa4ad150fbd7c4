"""core/ros_names.py: relative names, namespaces and frame prefixes (docs/design.md "Names")."""

from __future__ import annotations

import pytest

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.ros_names import (
    frame_prefix,
    in_namespace,
    normalise_namespace,
    relative,
)

pytestmark = pytest.mark.unit


def test_names_join_the_namespace_and_stay_put_without_one():
    assert relative("/hand/piezo") == "hand/piezo" == relative("hand/piezo")
    assert in_namespace("/hand/piezo", "") == "/hand/piezo"
    assert in_namespace("hand/piezo", "left") == "/left/hand/piezo"
    assert in_namespace("/sim/tick", "/a/b/") == "/a/b/sim/tick"
    assert [normalise_namespace(n) for n in ("", "/", "left", "/left/", "a/b")] == [
        "", "", "/left", "/left", "/a/b"]


@pytest.mark.parametrize("bad", ["1x", "le ft", "a//b", "a/-", 3])
def test_a_bad_namespace_is_a_config_error(bad):
    with pytest.raises(ConfigError):
        normalise_namespace(bad)


def test_frame_prefix_takes_robot_state_publishers_form():
    assert [frame_prefix(p) for p in ("", "/", "left", "left/", "/left", "a/b")] == [
        "", "", "left/", "left/", "left/", "a/b/"]
    with pytest.raises(ConfigError):
        frame_prefix(None)
