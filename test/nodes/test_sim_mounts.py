"""The sim_bridge node's mounts (grasp_nodes.core.mounts): it starts on the "seated" mount (the
§2.4 F/T plate without the peg), /sim/load_scene refuses an unknown mount with the list of
mounts and keeps the scene it has, and the node goes on serving: a next load with a known
mount works.

The node runs in this process (so the test can look at its pybullet world) on the session
domain; the probe node calls its service like any ROS client.
"""

from __future__ import annotations

import launch_fixtures
import pytest
from grasp_interfaces.srv import LoadScene
from rclpy.parameter import Parameter

from sim_bridge.node import SimBridgeNode

ros_domain = launch_fixtures.ros_domain
ros_probe = launch_fixtures.ros_probe

pytestmark = pytest.mark.integration
WAIT_S = 30.0


def _load(probe, mount: str) -> LoadScene.Response:
    request = LoadScene.Request()
    request.scene.hand = "sdm"
    request.scene.object.spec = "pvc_tube"
    request.scene.object.mount = mount
    answer = probe.call(LoadScene, "/sim/load_scene", request, timeout=WAIT_S)
    assert answer is not None, "no answer from /sim/load_scene"
    return answer


def test_seated_scenes_load_and_an_unknown_mount_is_refused(ros_probe):
    sim = SimBridgeNode(context=ros_probe.context, parameter_overrides=[
        Parameter("hand", value="sdm"), Parameter("object", value="pvc_tube"),
        Parameter("mount", value="seated")])
    ros_probe.executor.add_node(sim)
    try:
        assert sim.world.scene.mount == "seated" and not sim.world.obj.mount.peg
        body = sim.world.obj.body_id
        refused = _load(ros_probe, "glued")
        assert not refused.success
        assert refused.message == ("scene refused: unknown mount 'glued'; mounts: free, fixed, "
                                   "seated"), refused.message
        assert sim.world.obj.body_id == body and sim.world.scene.mount == "seated"
        loaded = _load(ros_probe, "fixed")  # still serving
        assert loaded.success, loaded.message
        assert sim.world.scene.mount == "fixed" and sim.world.obj.mount.peg
        loaded = _load(ros_probe, "seated")
        assert loaded.success and "mount=seated" in loaded.message, loaded.message
        assert not sim.world.obj.mount.peg
    finally:
        ros_probe.executor.remove_node(sim)
        sim.destroy_node()
