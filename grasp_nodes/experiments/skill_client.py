"""A small ROS client for the skill services and the simulator's services (trials, the demo,
the soak): /skills/<name>, /sim/judge, /sim/load_scene, /sim/reset - in the graph's namespace
(`namespace="left"`: /left/skills/<name>, ...; docs/design.md "Names")."""

from __future__ import annotations

import json
import math

import rclpy
from grasp_interfaces.srv import JudgeTrial, LoadScene, ResetScene, RunSkill
from rclpy.executors import SingleThreadedExecutor

from grasp_nodes.core.errors import GraspNodesError, SkillError
from grasp_nodes.core.ros_names import in_namespace, normalise_namespace
from grasp_nodes.nodes.runtime import spin_until

JUDGE_TIMEOUT_S = 180.0
SCENE_TIMEOUT_S = 120.0  # a load waits for the executor's safe stop when aborting a skill


class SkillClient:
    """`with SkillClient(domain_id) as c: c.run(...); c.judge(...)` on a private rclpy context;
    its node lives in the graph's `namespace`, so the relative service names resolve there."""

    def __init__(self, domain_id: int, name: str = "grasp_skill_client",
                 namespace: str = "") -> None:
        self.domain_id = domain_id
        self.name = name
        self.namespace = normalise_namespace(namespace)  # ConfigError before any rclpy

    def __enter__(self) -> SkillClient:
        self._context = rclpy.Context()
        rclpy.init(context=self._context, domain_id=self.domain_id)
        self._node = rclpy.create_node(self.name, namespace=self.namespace or None,
                                       context=self._context)
        self._clients: dict[str, object] = {}
        self._executor = SingleThreadedExecutor(context=self._context)  # two calls: plain
        self._executor.add_node(self._node)
        return self

    def __exit__(self, *exc) -> None:
        self._executor.remove_node(self._node)
        self._node.destroy_node()
        self._executor.shutdown(timeout_sec=1.0)
        rclpy.shutdown(context=self._context)

    def _call(self, srv_type, service: str, request, timeout_s: float):
        """Call `service` (a relative name, in the node's namespace)."""
        name = in_namespace(service, self.namespace)  # for the messages
        client = self._clients.get(name)
        if client is None:  # one client per service: a soak makes thousands of calls
            client = self._clients[name] = self._node.create_client(srv_type, service)
        if not spin_until(self._executor, client.service_is_ready, 60.0):
            raise GraspNodesError(f"service {name} is not available")
        future = client.call_async(request)
        if not spin_until(self._executor, future.done, timeout_s):
            client.remove_pending_request(future)
            raise GraspNodesError(f"{name} gave no answer within {timeout_s:.0f} s")
        return future.result()

    def run(self, skill: str, target=None, params: dict | None = None,
            timeout_s: float = 600.0) -> dict:
        """Call /skills/<skill>: with a target [x, y, z, yaw], else empty (perception)."""
        request = RunSkill.Request()
        if target is not None:
            x, y, z, yaw = (float(v) for v in target)
            request.has_target = True
            request.target.position.x, request.target.position.y = x, y
            request.target.position.z = z
            request.target.orientation.z = math.sin(yaw / 2)
            request.target.orientation.w = math.cos(yaw / 2)
        request.param_names = list(params or {})
        request.param_values = [json.dumps(v) for v in (params or {}).values()]
        response = self._call(RunSkill, f"skills/{skill}", request, timeout_s)
        if not response.accepted:
            raise SkillError(f"{in_namespace(f'skills/{skill}', self.namespace)} refused the "
                             f"request: {response.result.reason}")
        return result_dict(response.result)

    def load_scene(self, hand: str, object_spec: str, mount: str = "free", seed: int = 0,
                   arm: str = "", arm_start=(), abort_running: bool = False,
                   pose=(0.0, 0.0, 0.0)) -> str:
        """/sim/load_scene, the object at `pose` [x, y, yaw] (all 0: its spec's pose);
        GraspNodesError with the simulator's reason if refused (busy, bad scene). Returns
        its message."""
        request = LoadScene.Request(abort_running=abort_running)
        request.scene.hand, request.scene.seed, request.scene.arm = hand, int(seed), arm
        request.scene.arm_start = [float(v) for v in arm_start]
        request.scene.object.spec, request.scene.object.mount = object_spec, mount
        x, y, yaw = (float(v) for v in pose)
        request.scene.object.pose.position.x, request.scene.object.pose.position.y = x, y
        request.scene.object.pose.orientation.z = math.sin(yaw / 2)
        request.scene.object.pose.orientation.w = math.cos(yaw / 2)
        response = self._call(LoadScene, "sim/load_scene", request, SCENE_TIMEOUT_S)
        if not response.success:
            raise GraspNodesError(f"{in_namespace('sim/load_scene', self.namespace)} refused: "
                                  f"{response.message}")
        return response.message

    def reset(self, abort_running: bool = False) -> str:
        """/sim/reset; GraspNodesError with the reason if refused. Returns its message."""
        response = self._call(ResetScene, "sim/reset",
                              ResetScene.Request(abort_running=abort_running), SCENE_TIMEOUT_S)
        if not response.success:
            raise GraspNodesError(f"{in_namespace('sim/reset', self.namespace)} refused: "
                                  f"{response.message}")
        return response.message

    def judge(self, skill_outcome: str, shake: bool) -> dict:
        """The simulator's ground-truth judgement (/sim/judge), after an optional 3 s shake."""
        response = self._call(JudgeTrial, "sim/judge",
                              JudgeTrial.Request(skill_outcome=skill_outcome, shake=shake),
                              JUDGE_TIMEOUT_S)
        return json.loads(response.json)


def result_dict(msg) -> dict:
    """grasp_interfaces/SkillResult -> the dict of SkillResult.as_dict()."""
    extra = json.loads(msg.extra_json or "{}")
    trace = []
    for item in msg.state_trace:
        t, _, state = item.partition(":")
        trace.append([float(t), state])
    force = float(msg.max_planar_force_n)
    return {"skill": msg.skill, "success": bool(msg.success), "outcome": msg.outcome,
            "reason": msg.reason, "max_planar_force_n": force if math.isfinite(force) else None,
            "duration_s": float(msg.duration_s), "state_trace": trace,
            "final_contacts": extra.get("final_contacts", [])}
