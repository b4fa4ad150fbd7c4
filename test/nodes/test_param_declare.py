"""Nodes declare their ParamSchema (nodes/param_declare.py): descriptors from the table, and a
set_parameters outside the table's range refused with the validator's message while the node
keeps running and keeps its value.

Each node runs in this process beside the probe and is asked through its real
/<node>/set_parameters service, as `ros2 param set` would.
"""

from __future__ import annotations

import math

import launch_fixtures
import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.nodes.param_declare import declare_schema

ros_domain = launch_fixtures.ros_domain
ros_probe = launch_fixtures.ros_probe

pytestmark = pytest.mark.integration


def _double(name: str, value: float) -> ParameterMsg:
    return ParameterMsg(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                        double_value=value))


def _get(probe, node: str, name: str) -> ParameterValue:
    res = probe.call(GetParameters, f"/{node}/get_parameters",
                     GetParameters.Request(names=[name]))
    assert res is not None, f"/{node}/get_parameters did not answer"
    return res.values[0]


def _set(probe, node: str, *params: ParameterMsg):
    res = probe.call(SetParameters, f"/{node}/set_parameters",
                     SetParameters.Request(parameters=list(params)))
    assert res is not None, f"/{node}/set_parameters did not answer"
    return res.results


def _node_classes():
    from grasp_nodes.nodes.contact_detector_node import ContactDetectorNode
    from grasp_nodes.nodes.contact_markers_node import ContactMarkersNode
    from grasp_nodes.nodes.skill_executor_node import SkillExecutorNode
    from grasp_nodes.nodes.space_sweeper_node import SpaceSweeperNode
    from sim_bridge.node import SimBridgeNode
    return {"skill_executor": SkillExecutorNode, "space_sweeper": SpaceSweeperNode,
            "contact_markers": ContactMarkersNode, "sim_bridge": SimBridgeNode,
            "contact_detector": ContactDetectorNode}


# (node, a float parameter with a closed range, a value above it, an open-bound or rule case)
CASES = [
    ("skill_executor", "contacts_timeout_s", 61.0, ("gripper.rate_m_s", math.nan)),
    ("space_sweeper", "min_node_size", 0.5, ("min_node_size", math.inf)),
    ("contact_markers", "taxel_full_scale_n", 1e3, ("min_size_m", math.nan)),
    ("sim_bridge", "camera_height_m", 6.0, ("lockstep_resend_s", -math.inf)),
    # a rule ROS ranges cannot say: the dominance ratio is 0 (off) or > 1
    ("contact_detector", "truth_table.window_s", 2.0, ("truth_table.dominance_ratio", 0.5)),
]


@pytest.mark.parametrize("node_name, name, too_big, bad", CASES, ids=[c[0] for c in CASES])
def test_out_of_range_set_is_refused_and_the_node_keeps_running(ros_probe, tmp_path,
                                                                node_name, name, too_big, bad,
                                                                monkeypatch):
    monkeypatch.chdir(tmp_path)  # space_sweeper creates its maps_dir under the working dir
    cls = _node_classes()[node_name]
    module = __import__(cls.__module__, fromlist=["PARAMS"])
    spec = module.PARAMS[name]
    node = cls(context=ros_probe.context)
    ros_probe.executor.add_node(node)
    try:
        desc = ros_probe.call(DescribeParameters, f"/{node_name}/describe_parameters",
                              DescribeParameters.Request(names=[name])).descriptors[0]
        assert (desc.floating_point_range[0].from_value,
                desc.floating_point_range[0].to_value) == spec.closed_range()
        assert desc.description.startswith(spec.description[:30])
        assert desc.additional_constraints == spec.allowed()

        before = _get(ros_probe, node_name, name).double_value
        assert before == spec.default
        result = _set(ros_probe, node_name, _double(name, too_big))[0]
        assert not result.successful and name in result.reason, result.reason
        assert f"{spec.hi:g}".rstrip("0") in result.reason or str(spec.hi) in result.reason
        bad_name, bad_value = bad
        result = _set(ros_probe, node_name, _double(bad_name, bad_value))[0]
        assert not result.successful and bad_name in result.reason, result.reason
        assert _get(ros_probe, node_name, name).double_value == before  # value kept

        read_only = [s for s in module.PARAMS if s.read_only and s.type == "float"]
        for ro in read_only[:1]:  # read-only: refused by rclpy before any validator
            result = _set(ros_probe, node_name, _double(ro.name, ro.default))[0]
            assert not result.successful and "read-only" in result.reason, result.reason

        ok = (spec.closed_range()[0] + spec.closed_range()[1]) / 2
        result = _set(ros_probe, node_name, _double(name, ok))[0]
        assert result.successful, result.reason  # still serving, and takes a good value
        assert _get(ros_probe, node_name, name).double_value == ok
    finally:
        ros_probe.executor.remove_node(node)
        node.destroy_node()


def test_a_bad_start_value_stops_the_node_before_it_runs(ros_probe):
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from grasp_nodes.core.param_schema import ParamSchema, ParamSpec

    schema = ParamSchema("p", (ParamSpec("gain", 1.0, "open bound: ROS cannot check it",
                                         lo=0.0, lo_open=True, hi=math.inf),))
    node = Node("p", context=ros_probe.context,
                parameter_overrides=[Parameter("gain", value=0.0)])
    try:
        with pytest.raises(ConfigError, match=r"'gain' must be a float, finite, in \(0, inf\)"):
            declare_schema(node, schema)
    finally:
        node.destroy_node()


def test_the_lockstep_watchdog_wakes_five_times_per_resend_period_and_follows_a_new_one(
        ros_probe):
    """The lockstep timer only re-announces an unanswered tick: it wakes lockstep_resend_s / 5
    (at most 0.1 s), not at 50 Hz, and a new lockstep_resend_s retimes it."""
    from rclpy.parameter import Parameter

    from sim_bridge.node import SimBridgeNode

    node = SimBridgeNode(context=ros_probe.context)
    try:
        assert node.get_parameter("pacing").value == "lockstep"
        assert node._timer.timer_period_ns == pytest.approx(0.1e9)  # default 0.5 s / 5
        assert node.set_parameters([Parameter("lockstep_resend_s", value=0.2)])[0].successful
        assert node._timer.timer_period_ns == pytest.approx(0.04e9)
        assert not node.set_parameters([Parameter("lockstep_resend_s", value=-1.0)])[0].successful
        assert node._timer.timer_period_ns == pytest.approx(0.04e9)  # refused: kept
    finally:
        node.destroy_node()
