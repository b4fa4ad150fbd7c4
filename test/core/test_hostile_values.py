"""Values a fuzzer sends that once escaped the typed errors or stalled a node: integers beyond
float range and kilobyte or deeply nested YAML in RunSkill.param_values (refused as
SkillError), map cells too fine to sweep (MapError)."""

from __future__ import annotations

import pytest

from grasp_nodes.core.errors import SkillError
from grasp_nodes.core.skills import make_skill

pytestmark = pytest.mark.unit


def test_a_skill_parameter_beyond_float_range_is_refused():
    with pytest.raises(SkillError, match=r"must be a number.*\(401 characters\)"):
        make_skill("surface_grasp", {"lift_m": 10**400})


@pytest.mark.parametrize("text, needle", [
    ("1" + "0" * 400, "characters long"),
    ("[" * 2000 + "]" * 2000, "characters long"),
    ("9" * 5000, "characters long"),
    ("[1, 2", "not a YAML scalar"),
    ("!!python/object:os.system", "not a YAML scalar"),
])
def test_param_values_that_are_not_short_yaml_scalars_are_refused(text, needle):
    from grasp_nodes.nodes.skill_executor_node import _parse_overrides

    with pytest.raises(SkillError, match=needle):
        _parse_overrides(["lift_m"], [text])


def test_nested_yaml_within_the_length_limit_is_refused_by_the_parameter_check():
    from grasp_nodes.nodes.skill_executor_node import _parse_overrides

    overrides = _parse_overrides(["lift_m"], ["[" * 100 + "]" * 100])
    with pytest.raises(SkillError, match="must be a number"):
        make_skill("surface_grasp", overrides)


@pytest.mark.parametrize("dims, size", [(2, 1e-9), (2, 1e-5), (2, 9e-5), (3, 1e-5),
                                        (3, 9e-4)])
def test_map_cells_finer_than_the_floor_are_refused(dims, size):
    """~/set_target_volume once accepted 1 nm cells: the next finger sweep never ended."""
    from grasp_nodes.core.errors import MapError
    from grasp_nodes.core.space_sweeper import SpaceSweeper

    lo, hi = [-0.1] * dims, [0.1] * dims
    sw = SpaceSweeper(dims, lo, hi, 0.002)
    with pytest.raises(MapError, match="finer than"):
        sw.set_volume(lo, hi, size)
    assert sw.min_node_size == 0.002  # unchanged
    sw.set_volume(lo, hi, {2: 1e-4, 3: 1e-3}[dims])  # the floor itself is allowed


@pytest.mark.parametrize("t, start", [(float("inf"), 0), (float("nan"), 0), (1e308, 0),
                                      (2.0**31, 0), (10.0, 2**31 - 5)])
def test_times_that_are_no_ros_time_are_a_sensor_error(t, start):
    """A SimTick with sim_time_s = 1e308 once made the contact detector's /contacts stamp
    raise OverflowError inside its callback (found by the long fuzz)."""
    from grasp_nodes.core.errors import SensorError
    from grasp_nodes.ros_conversions import from_time, to_time

    with pytest.raises(SensorError, match="not a ROS time"):
        to_time(t, start)
    assert from_time(to_time(-0.5)) == -0.5 and from_time(to_time(12.25, 7), 7) == 12.25
