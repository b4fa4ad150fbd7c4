"""The skill executor's actions: each skill as `/skills/<name>/run` (grasp_interfaces/action/
RunSkill) and the hand as `/gripper_controller/gripper_cmd` (control_msgs/action/
GripperCommand, MoveIt's default name; remap it like any name with `-r FROM:=TO`). The names
are relative: in the executor's namespace (`/left/skills/<name>/run` under namespace left).

Only the action plumbing lives here; every decision is the executor's, through the methods its
services use too (`start_skill` / `start_gripper`, `abort`, `wait_done`), so a skill runs,
refuses, cancels and stops the same way whichever interface asked:
- goal: started in the goal callback. A goal the executor cannot start now (busy with another
  skill or gripper motion, a scene change, or a bad goal) is rejected; the reason is logged
  (a goal response has no field for it), and the service /skills/<name> gives it in words.
- feedback: the run's SkillFeedback (RunSkill) or the gripper's position/effort/stalled/
  reached_goal (GripperCommand), published from the control tick every
  `action_feedback_every` ticks.
- cancel: accepted at once and handed to the executor's safe abort (the /skills/cancel path:
  from the next control tick the arm is stopped and the hand opened for SAFE_OPEN_S); the goal
  ends CANCELED when that abort is what ended it.
- result: SkillResult (RunSkill) / the gripper's status (GripperCommand); SUCCEEDED when the
  run succeeded, ABORTED otherwise (outcome and reason in the RunSkill result).

The servers live on the executor's service host node (runtime.BlockingServiceHost): an
execute callback waits as long as its run, like a RunSkill service call. Name remaps
(`-r /gripper_controller/gripper_cmd:=/left/gripper_cmd`) are applied here (`remapped`): the
rcl_action of the Jazzy wheels does not remap action names (ros2/ros2#1312; rcl added it in
ros2/rcl#1170, after Jazzy's rcl); a remapped name matches no further rule, so an rcl that
does remap too changes nothing.
"""

from __future__ import annotations

import math
import sys
import threading
import traceback
from collections.abc import Callable, Sequence
from typing import Any, Protocol

from control_msgs.action import GripperCommand
from grasp_interfaces.action import RunSkill as RunSkillAction
from grasp_interfaces.msg import SkillFeedback
from grasp_interfaces.msg import SkillResult as SkillResultMsg
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node

from grasp_nodes.core.errors import GraspNodesError
from grasp_nodes.core.skills.gripper_motion import GripperGoal
from grasp_nodes.nodes.runtime import service_remaps

GRIPPER_ACTION = "gripper_controller/gripper_cmd"  # relative (design.md "Names")
CANCEL_REASON = "cancelled by an action cancel request"


def skill_action_name(skill: str) -> str:
    return f"skills/{skill}/run"


def remapped(name: str, rules: Sequence[str], namespace: str = "/") -> str:
    """`name` (absolute) after the first matching `FROM:=TO` rule of `rules` (service_remaps'
    list: "-r", rule, ...); a relative FROM or TO is taken in `namespace`."""
    def expand(n: str) -> str:
        return n if n.startswith("/") else f"{namespace.rstrip('/')}/{n}"

    for rule in rules[1:]:
        src, sep, dst = rule.partition(":=")
        if sep and src != "-r" and expand(src) == name:
            return expand(dst)
    return name


class Executor(Protocol):
    """What the actions need of the skill executor node."""

    def start_skill(self, name: str, request: Any) -> Any: ...
    def start_gripper(self, goal: GripperGoal) -> Any: ...
    def abort(self, run: Any, reason: str) -> Any: ...
    def wait_done(self, run: Any) -> bool: ...
    def get_logger(self) -> Any: ...
    def get_name(self) -> str: ...


class SkillActions:
    """The action servers of one skill executor (module doc), created on `host`."""

    def __init__(self, executor: Executor, host: Node, skills: Sequence[str],
                 result_msg: Callable[[Any], SkillResultMsg],
                 ros_args: Sequence[str] | None = None) -> None:
        """`ros_args`: the executor's ROS arguments (its cli_args, else sys.argv), whose name
        remaps apply to the action names as runtime.BlockingServiceHost applies them to the
        services."""
        rules = service_remaps(sys.argv if ros_args is None else ros_args,
                               executor.get_name())

        def name(action: str) -> str:  # expanded here: the rules match absolute names
            ns = host.get_namespace()
            return remapped(f"{ns.rstrip('/')}/{action}", rules, ns)

        self._ex = executor
        self._result_msg = result_msg  # core SkillResult -> its message (the node's converter)
        self._log = executor.get_logger()
        # goal callback -> accepted callback of the same goal: rclpy calls both in one task,
        # with no suspension between them, on one thread
        self._started = threading.local()
        self._runs: dict[bytes, Any] = {}  # goal id -> its run
        group = ReentrantCallbackGroup()
        self._servers = [
            ActionServer(host, RunSkillAction, name(skill_action_name(skill)),
                         execute_callback=self._execute_skill,
                         goal_callback=lambda goal, n=skill: self._on_goal(
                             n, lambda: executor.start_skill(n, goal)),
                         handle_accepted_callback=self._on_accepted,
                         cancel_callback=self._on_cancel, callback_group=group)
            for skill in skills]
        self._servers.append(ActionServer(
            host, GripperCommand, name(GRIPPER_ACTION), execute_callback=self._execute_gripper,
            goal_callback=lambda goal: self._on_goal("gripper_command", lambda: (
                executor.start_gripper(GripperGoal(float(goal.command.position),
                                                   float(goal.command.max_effort))))),
            handle_accepted_callback=self._on_accepted, cancel_callback=self._on_cancel,
            callback_group=group))

    def destroy(self) -> None:
        for server in self._servers:
            server.destroy()

    # ---- goal, cancel ---------------------------------------------------------------------
    def _on_goal(self, name: str, start: Callable[[], Any]) -> GoalResponse:
        try:
            run = start()
        except (GraspNodesError, ValueError) as exc:
            self._log.warning(f"action goal for {name} rejected: {exc}")
            return GoalResponse.REJECT
        except Exception:  # a bug: say so loudly, but answer the goal (as service_guard does)
            self._log.error(f"action goal for {name}: unexpected error (rejected):\n"
                            f"{traceback.format_exc()}")
            return GoalResponse.REJECT
        self._started.run = run
        return GoalResponse.ACCEPT

    def _on_accepted(self, goal_handle: ServerGoalHandle) -> None:
        self._runs[bytes(goal_handle.goal_id.uuid)] = self._started.__dict__.pop("run")
        goal_handle.execute()

    def _on_cancel(self, goal_handle: ServerGoalHandle) -> CancelResponse:
        run = self._runs.get(bytes(goal_handle.goal_id.uuid))
        if run is None or run.done.is_set():
            return CancelResponse.REJECT  # ended already: nothing to cancel
        self._ex.abort(run, CANCEL_REASON)
        return CancelResponse.ACCEPT

    # ---- execute --------------------------------------------------------------------------
    def _wait(self, goal_handle: ServerGoalHandle, feedback: Callable[[Any], None]):
        """The goal's run, once it ended (None on shutdown); feedback from its ticks."""
        run = self._runs.get(bytes(goal_handle.goal_id.uuid))
        if run is None:
            return None
        run.on_feedback = lambda msg: feedback(msg) if goal_handle.is_active else None
        try:
            return run if self._ex.wait_done(run) else None
        finally:
            run.on_feedback = None
            self._runs.pop(bytes(goal_handle.goal_id.uuid), None)

    @staticmethod
    def _conclude(goal_handle: ServerGoalHandle, run: Any) -> None:
        """SUCCEEDED / CANCELED (our abort ended it) / ABORTED."""
        if run is None:
            goal_handle.abort()
        elif run.result.success:
            goal_handle.succeed()
        elif goal_handle.is_cancel_requested and run.result.outcome == "aborted":
            goal_handle.canceled()
        else:
            goal_handle.abort()

    def _execute_skill(self, goal_handle: ServerGoalHandle) -> RunSkillAction.Result:
        run = self._wait(goal_handle, lambda msg: goal_handle.publish_feedback(
            RunSkillAction.Feedback(feedback=msg)))
        self._conclude(goal_handle, run)
        if run is None:
            return RunSkillAction.Result(result=SkillResultMsg(
                outcome="aborted", reason="skill_executor is shutting down",
                max_planar_force_n=math.nan))
        return RunSkillAction.Result(result=self._result_msg(run.result))

    def _execute_gripper(self, goal_handle: ServerGoalHandle) -> GripperCommand.Result:
        motion: list[Any] = []

        def feedback(_msg: SkillFeedback) -> None:
            goal_handle.publish_feedback(GripperCommand.Feedback(**_status(motion[0])))

        run = self._runs.get(bytes(goal_handle.goal_id.uuid))
        if run is not None:
            motion.append(run.skill)
        run = self._wait(goal_handle, feedback)
        self._conclude(goal_handle, run)
        return GripperCommand.Result(**_status(run.skill)) if run is not None else \
            GripperCommand.Result(position=math.nan, effort=math.nan)


def _status(motion: Any) -> dict[str, Any]:
    st = motion.status()
    return {"position": st.position, "effort": st.effort, "stalled": st.stalled,
            "reached_goal": st.reached_goal}
