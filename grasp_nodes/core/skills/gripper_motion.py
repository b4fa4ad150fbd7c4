"""A gripper motion: close (or open) the hand to a closure with an effort limit, stopping each
finger on contact - what control_msgs/action/GripperCommand asks of a hand (docs/design.md
"GripperCommand"). ROS-free, driven like a skill (start, tick, done, result), so the skill
executor runs it through the same code path as the grasping skills: one run at a time, the
same cancel and safe stop. It is not a grasping skill (no target, no lift) and is not
registered in SKILLS.

Per hand (only hands with position-controlled tendon servos, the i-HY of §6.3):
- `position` = tendon spool travel in m from the open stop (0 = open, the hand's
  `travel_max`, 0.045 m on the i-HY, = fully closed), the same for every finger: the
  actuator's own coordinate, as a single-joint gripper reports its joint position.
- `max_effort` = tendon tension in N (servo load / spool radius); on the i-HY it is the
  servo torque limit max_effort * r_spool, enforced here: a finger stops pulling in once its
  measured tension reaches it. 0 (the upstream "no limit") = EFFORT_CAP of the servo's torque
  limit.
- Each finger moves to `position` at `rate_m_s`. A finger the contact detector reports in
  contact (taxels, §5.3) goes on at `squeeze_rate_m_s` until its tension reaches max_effort
  (stopped "effort") or `position` (stopped "target"). A finger whose tension reaches
  max_effort without a contact stops too ("effort": blocked, not on the object).
- Ends once every finger stopped and `settle_s` passed: `stalled` = some finger stopped on
  contact at max_effort (fingers stopped on contact, not a velocity timeout); `reached_goal` =
  every finger stopped at `position` and its measured travel is within `tolerance_m` of it.
  The reported `position` is the mean measured travel, `effort` the largest finger tension.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from grasp_nodes.core.errors import SkillError
from grasp_nodes.core.hand_port import ArmCmd, HandCmd, HandInfo, SensorBatch
from grasp_nodes.core.skills.base import Param, Skill, SkillRequest
from grasp_nodes.core.skills.ihy_common import CONTROL_DT, TRUSTED_SOURCES, finger_in_contact

NAME = "gripper_command"
EFFORT_CAP = 0.9  # max_effort 0: this fraction of the servo torque limit (the PD saturates)
GIVE_WAY = 0.1  # a finger at max_effort lets out tendon above (1 + this) x max_effort


@dataclass(frozen=True)
class GripperGoal:
    """control_msgs/GripperCommand: closure (m of tendon travel) and effort limit (N)."""

    position: float
    max_effort: float


@dataclass(frozen=True)
class GripperStatus:
    """What GripperCommand's feedback and result report."""

    position: float  # m, mean measured travel (NaN before the first servo sample)
    effort: float  # N, largest measured finger tension
    stalled: bool
    reached_goal: bool


def closure_range(hand: HandInfo) -> tuple[float, float]:
    """The hand's `position` range (m of tendon travel); SkillError if GripperCommand has no
    meaning on it (no position-controlled tendon servos)."""
    if hand.actuator_mode != "position" or "travel_max" not in hand.params:
        raise SkillError(f"GripperCommand needs position-controlled tendon servos (i-HY); "
                         f"hand {hand.name!r} has actuator mode {hand.actuator_mode!r}")
    return float(hand.params.get("travel_min", 0.0)), float(hand.params["travel_max"])


def effort_limit_n(hand: HandInfo) -> float:
    """The largest tension the servos can hold (N): EFFORT_CAP of torque limit / spool radius."""
    return EFFORT_CAP * float(hand.params["servo_torque_limit_nm"]) / float(
        hand.params["r_spool_m"])


class GripperMotion(Skill):
    """Close/open to a GripperGoal (module doc). Construct, then `check(hand)` before use."""

    name: ClassVar[str] = NAME
    hands: ClassVar[tuple[str, ...]] = ("ihy",)
    summary: ClassVar[str] = "control_msgs/GripperCommand: closure with an effort limit"
    PARAMS: ClassVar[dict[str, Param]] = {
        "rate_m_s": Param(0.01, 0.0005, 0.1, "tendon travel rate while moving (as the i-HY "
                          "skills' close_rate_m_s)"),
        "squeeze_rate_m_s": Param(0.002, 0.0001, 0.05, "tendon travel rate after contact, "
                                  "until max_effort (slow: the servo load is sampled at 20 Hz)"),
        "settle_s": Param(0.3, 0.0, 5.0, "wait after every finger stopped"),
        "tolerance_m": Param(0.001, 0.0, 0.01, "reached_goal: measured travel this close to "
                             "position"),
    }
    COMMON: ClassVar[dict[str, Param]] = {
        "timeout_s": Param(20.0, 0.1, 3600.0, "give up after this long (s)"),
    }

    def __init__(self, goal: GripperGoal, params: dict[str, Any] | None = None) -> None:
        super().__init__(params)
        self.goal = goal
        self.limit_n = math.nan
        self.cmd_travel: dict[str, float] = {}
        self.stopped: dict[str, str] = {}  # finger -> "target" | "effort" | "max"
        self.touched: set[str] = set()
        self.travel: dict[str, float] = {}  # measured, per finger
        self.tension: dict[str, float] = {}

    # ---- validation ----------------------------------------------------------------------
    def check(self, hand: HandInfo) -> None:
        """SkillError unless the goal is executable on `hand` (changes nothing)."""
        lo, hi = closure_range(hand)
        p, e = float(self.goal.position), float(self.goal.max_effort)
        if not (math.isfinite(p) and math.isfinite(e)):
            raise SkillError(f"position and max_effort must be finite, got {p}, {e}")
        if not lo <= p <= hi:
            raise SkillError(f"position {p} m outside the hand's closure range [{lo}, {hi}] m "
                             "(tendon travel from the open stop)")
        cap = effort_limit_n(hand)
        if e < 0.0 or e > cap:
            raise SkillError(f"max_effort {e} N outside [0, {cap:.1f}] N (tendon tension; "
                             "0 = the servos' limit)")

    # ---- lifecycle ------------------------------------------------------------------------
    def start(self, request: SkillRequest, hand: HandInfo, t: float) -> None:
        if self.state != "idle":
            raise SkillError("gripper motion already started")
        self.check(hand)
        params = self.resolve_params(request.params, base=self.p)
        if request.timeout_s is not None:
            params["timeout_s"] = self.COMMON["timeout_s"].check("timeout_s", request.timeout_s)
        self.p, self.hand, self.request = params, hand, request
        self.limit_n = float(self.goal.max_effort) or effort_limit_n(hand)
        self.t_start = self.t_state = float(t)
        self._begin(t)

    def first_state(self) -> str:
        return "measure"

    def status(self) -> GripperStatus:
        travel = list(self.travel.values())
        position = float(np.mean(travel)) if travel else math.nan
        effort = max(self.tension.values(), default=0.0)
        fingers = self.hand.fingers if self.hand is not None else ()
        done = len(self.stopped) == len(fingers) and bool(fingers)
        stalled = done and any(self.stopped[f] in ("effort", "max") and f in self.touched
                               for f in fingers)
        reached = done and all(
            self.stopped[f] == "target"
            and abs(self.travel.get(f, math.inf) - self.goal.position) <= self.p["tolerance_m"]
            for f in fingers)
        return GripperStatus(position, float(effort), bool(stalled), bool(reached))

    # ---- states ---------------------------------------------------------------------------
    def _read_servos(self, batch: SensorBatch) -> bool:
        """Latest measured travel and tension per finger; False before the first sample."""
        if batch.servos:
            s = batch.servos[-1]
            r = float(self.hand.params["r_spool_m"])
            effort = np.zeros(len(s.names)) if s.effort is None else np.asarray(s.effort)
            for name, pos, load in zip(s.names, np.asarray(s.position), effort, strict=True):
                finger = name.removesuffix("_tendon")
                self.travel[finger], self.tension[finger] = float(pos), float(load) / r
        return len(self.travel) == len(self.hand.fingers)

    def _cmd(self) -> tuple[ArmCmd, HandCmd]:
        return ArmCmd("hold"), HandCmd("position", {f"{f}_tendon": v
                                                    for f, v in self.cmd_travel.items()})

    def _on_measure(self, batch, contacts, t):
        """Wait for a servo sample (20 Hz): the motion starts from the measured travel."""
        if not self._read_servos(batch):
            return ArmCmd("hold"), HandCmd("hold")
        self.cmd_travel = dict(self.travel)
        self.goto("move", t)
        return self._on_move(batch, contacts, t)

    def _on_move(self, batch, contacts, t):
        self._read_servos(batch)
        target, lo_hi = float(self.goal.position), closure_range(self.hand)
        for f in self.hand.fingers:
            if self.stopped.get(f) == "effort":
                self._give_way(f)
            if f in self.stopped:
                continue
            s = self.cmd_travel[f]
            closing = target > s
            if closing and contacts is not None and finger_in_contact(
                    self.hand, contacts, f, sources=TRUSTED_SOURCES):
                self.touched.add(f)
            if closing and self.tension.get(f, 0.0) >= self.limit_n:
                self.stopped[f] = "effort"
                continue
            rate = self.p["squeeze_rate_m_s"] if f in self.touched else self.p["rate_m_s"]
            step = rate * CONTROL_DT
            s = min(s + step, target) if closing else max(s - step, target)
            self.cmd_travel[f] = s
            if s == target:
                self.stopped[f] = "target"
            elif s >= lo_hi[1]:
                self.stopped[f] = "max"
        if len(self.stopped) == len(self.hand.fingers):
            self.extra["stopped"] = dict(self.stopped)
            self.goto("settle", t)
        return self._cmd()

    def _give_way(self, f: str) -> None:
        """A finger held at max_effort whose tension rose beyond it by GIVE_WAY (the other
        fingers squeezing the object against it, the servo still taking up its lag) lets the
        tendon out at the squeeze rate: the limit holds as a torque limit would, rather than
        only stopping the pull."""
        if self.tension.get(f, 0.0) > (1.0 + GIVE_WAY) * self.limit_n:
            self.cmd_travel[f] = max(self.cmd_travel[f] - self.p["squeeze_rate_m_s"] * CONTROL_DT,
                                     closure_range(self.hand)[0])

    def _on_settle(self, batch, contacts, t):
        self._read_servos(batch)
        for f in self.hand.fingers:
            if self.stopped.get(f) == "effort":
                self._give_way(f)
        if self.elapsed(t) >= self.p["settle_s"]:
            st = self.status()
            self.extra.update(position_m=st.position, effort_n=st.effort, stalled=st.stalled,
                              reached_goal=st.reached_goal, touched=sorted(self.touched))
            why = ("stalled on contact at max_effort" if st.stalled else
                   "reached the position" if st.reached_goal else
                   "stopped short of the position without a contact at max_effort")
            self.finish("success", why, t)
        return self._cmd()
