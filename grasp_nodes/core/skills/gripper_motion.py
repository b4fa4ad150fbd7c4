"""A gripper motion: close (or open) the hand to a closure with an effort limit, stopping each
finger on contact - what control_msgs/action/GripperCommand asks of a hand (docs/design.md
"GripperCommand"). ROS-free, driven like a skill (start, tick, done, result), so the skill
executor runs it through the same code path as the grasping skills: one run at a time, the
same cancel and safe stop. It is not a grasping skill (no target, no lift) and is not
registered in SKILLS.

Per hand (`gripper_spec`; the test finger has no actuator and refuses):
- `position` = tendon spool travel in m from the open stop (0 = open), the actuator's own
  coordinate, as a single-joint gripper reports its joint position. i-HY: each finger's servo
  spool, all to the same travel, up to `servo.travel_max` (0.045 m). SDM: the one motor spool
  of the pulley-tree tendon in its position mode (spool and tendon through the series spring),
  up to the full finger excursion plus the series spring's stretch at max_tension_n
  (r_prox * proximal range + r_dist * distal range + max_tension / series_k = 0.043 m).
- `max_effort` = tendon tension in N, enforced here: an actuator stops pulling in once its
  measured tension reaches it. i-HY: servo load / spool radius, so a servo torque limit of
  max_effort * r_spool; SDM: the motor tendon tension (4 x each finger's). 0 (the upstream
  "no limit") = the hand's limit: EFFORT_CAP of the i-HY servo's torque limit (the PD
  saturates at it), the SDM's max_tension_n.
- Each actuator moves to `position` at `rate_m_s`. One whose finger(s) the contact detector
  reports in contact (i-HY: taxels, as its skills; SDM: any source, the piezo pads §2.2) goes on
  at `squeeze_rate_m_s` until its tension reaches max_effort (stopped "effort") or `position`
  (stopped "target"). One whose tension reaches max_effort without a contact stops too
  ("effort": blocked, not on the object). One stopped at max_effort lets tendon out again
  while its tension exceeds it by GIVE_WAY.
- Ends once every actuator stopped and `settle_s` passed: `stalled` = some actuator stopped on
  contact at max_effort (fingers stopped on contact, not a velocity timeout); `reached_goal` =
  every actuator stopped at `position` and its measured travel is within `tolerance_m` of it.
  The reported `position` is the mean measured travel, `effort` the largest tension.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from grasp_nodes.core.errors import SkillError
from grasp_nodes.core.hand_port import ArmCmd, HandCmd, HandInfo, SensorBatch
from grasp_nodes.core.skills.base import Param, Skill, SkillRequest
from grasp_nodes.core.skills.ihy_common import CONTROL_DT, TRUSTED_SOURCES

NAME = "gripper_command"
EFFORT_CAP = 0.9  # max_effort 0: this fraction of the servo torque limit (the PD saturates)
GIVE_WAY = 0.1  # an actuator at max_effort lets out tendon above (1 + this) x max_effort


@dataclass(frozen=True)
class GripperGoal:
    """control_msgs/GripperCommand: closure (m of tendon travel) and effort limit (N)."""

    position: float
    max_effort: float


@dataclass(frozen=True)
class GripperStatus:
    """What GripperCommand's feedback and result report."""

    position: float  # m, mean measured travel (NaN before the first servo sample)
    effort: float  # N, largest measured tendon tension
    stalled: bool
    reached_goal: bool


@dataclass(frozen=True)
class GripperSpec:
    """What GripperCommand drives on one hand (module doc)."""

    actuators: dict[str, tuple[str, ...]]  # actuator -> the fingers it closes
    travel: tuple[float, float]  # position range, m of spool travel
    effort_cap_n: float  # the largest max_effort (and the limit of max_effort 0), N
    tension_per_effort: float  # servo sample effort -> tendon tension (N)
    sources: frozenset[str] | None  # contact sources that count (None: any)


def gripper_spec(hand: HandInfo) -> GripperSpec:
    """The hand's GripperCommand definition; SkillError on a hand without one."""
    q = hand.params
    if hand.actuator_mode == "position" and "travel_max" in q:  # i-HY: a servo per finger
        r = float(q["r_spool_m"])
        return GripperSpec(
            {f"{f}_tendon": (f,) for f in hand.fingers},
            (float(q.get("travel_min", 0.0)), float(q["travel_max"])),
            EFFORT_CAP * float(q["servo_torque_limit_nm"]) / r, 1.0 / r, TRUSTED_SOURCES)
    if hand.actuator_mode == "tension" and len(hand.actuators) == 1:  # SDM: one pulley tree
        t_max = float(q["max_tension_n"])
        excursion = (float(q["proximal_pulley_r_m"]) * float(q["proximal_range_rad"])
                     + float(q["distal_pulley_r_m"]) * float(q["distal_range_rad"]))
        return GripperSpec({hand.actuators[0]: tuple(hand.fingers)},
                           (0.0, excursion + t_max / float(q["series_k_n_per_m"])),
                           t_max, 1.0, None)
    raise SkillError(f"GripperCommand needs tendon actuators (i-HY, SDM); hand {hand.name!r} "
                     f"has actuator mode {hand.actuator_mode!r}")


def closure_range(hand: HandInfo) -> tuple[float, float]:
    """The hand's `position` range (m of tendon spool travel)."""
    return gripper_spec(hand).travel


def effort_limit_n(hand: HandInfo) -> float:
    """The largest max_effort of the hand (N), also what max_effort 0 means."""
    return gripper_spec(hand).effort_cap_n


def _touching(contacts, hand: HandInfo, fingers: tuple[str, ...],
              sources: frozenset[str] | None) -> bool:
    return any(s.in_contact and (sources is None or set(s.sources) & sources)
               for n, s in contacts.links.items() if hand.link(n).finger in fingers)


class GripperMotion(Skill):
    """Close/open to a GripperGoal (module doc). Construct, then `check(hand)` before use."""

    name: ClassVar[str] = NAME
    hands: ClassVar[tuple[str, ...]] = ("ihy", "sdm")
    summary: ClassVar[str] = "control_msgs/GripperCommand: closure with an effort limit"
    PARAMS: ClassVar[dict[str, Param]] = {
        "rate_m_s": Param(0.01, 0.0005, 0.1, "tendon travel rate while moving (as the i-HY "
                          "skills' close_rate_m_s)"),
        "squeeze_rate_m_s": Param(0.002, 0.0001, 0.05, "tendon travel rate after contact, "
                                  "until max_effort (slow: the servo load is sampled at 20 Hz)"),
        "settle_s": Param(0.3, 0.0, 5.0, "wait after every actuator stopped"),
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
        self.spec: GripperSpec | None = None
        self.cmd_travel: dict[str, float] = {}  # per actuator
        self.stopped: dict[str, str] = {}  # actuator -> "target" | "effort" | "max"
        self.touched: set[str] = set()  # actuators whose fingers touched
        self.travel: dict[str, float] = {}  # measured, per actuator
        self.tension: dict[str, float] = {}

    # ---- validation ----------------------------------------------------------------------
    def check(self, hand: HandInfo) -> None:
        """SkillError unless the goal is executable on `hand` (changes nothing)."""
        spec = gripper_spec(hand)
        lo, hi = spec.travel
        p, e = float(self.goal.position), float(self.goal.max_effort)
        if not (math.isfinite(p) and math.isfinite(e)):
            raise SkillError(f"position and max_effort must be finite, got {p}, {e}")
        if not lo <= p <= hi:
            raise SkillError(f"position {p} m outside the hand's closure range [{lo}, {hi:.4f}] m "
                             "(tendon travel from the open stop)")
        cap = spec.effort_cap_n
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
        self.spec = gripper_spec(hand)
        self.limit_n = float(self.goal.max_effort) or self.spec.effort_cap_n
        self.t_start = self.t_state = float(t)
        self._begin(t)

    def first_state(self) -> str:
        return "measure"

    def status(self) -> GripperStatus:
        travel = list(self.travel.values())
        position = float(np.mean(travel)) if travel else math.nan
        effort = max(self.tension.values(), default=0.0)
        acts = tuple(self.spec.actuators) if self.spec is not None else ()
        done = len(self.stopped) == len(acts) and bool(acts)
        stalled = done and any(self.stopped[a] in ("effort", "max") and a in self.touched
                               for a in acts)
        reached = done and all(
            self.stopped[a] == "target"
            and abs(self.travel.get(a, math.inf) - self.goal.position) <= self.p["tolerance_m"]
            for a in acts)
        return GripperStatus(position, float(effort), bool(stalled), bool(reached))

    # ---- states ---------------------------------------------------------------------------
    def _read_servos(self, batch: SensorBatch) -> bool:
        """Latest measured travel and tension per actuator; False before the first sample."""
        if batch.servos:
            s = batch.servos[-1]
            k = self.spec.tension_per_effort
            effort = np.zeros(len(s.names)) if s.effort is None else np.asarray(s.effort)
            for name, pos, load in zip(s.names, np.asarray(s.position), effort, strict=True):
                if name in self.spec.actuators:
                    self.travel[name], self.tension[name] = float(pos), float(load) * k
        return len(self.travel) == len(self.spec.actuators)

    def _cmd(self) -> tuple[ArmCmd, HandCmd]:
        return ArmCmd("hold"), HandCmd("position", dict(self.cmd_travel))

    def _on_measure(self, batch, contacts, t):
        """Wait for a servo sample (20 Hz): the motion starts from the measured travel."""
        if not self._read_servos(batch):
            return ArmCmd("hold"), HandCmd("hold")
        self.cmd_travel = dict(self.travel)
        self.goto("move", t)
        return self._on_move(batch, contacts, t)

    def _on_move(self, batch, contacts, t):
        self._read_servos(batch)
        target, lo_hi = float(self.goal.position), self.spec.travel
        for f, fingers in self.spec.actuators.items():  # f: an actuator
            if self.stopped.get(f) == "effort":
                self._give_way(f)
            if f in self.stopped:
                continue
            s = self.cmd_travel[f]
            closing = target > s
            if closing and contacts is not None and _touching(contacts, self.hand, fingers,
                                                              self.spec.sources):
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
        if len(self.stopped) == len(self.spec.actuators):
            self.extra["stopped"] = dict(self.stopped)
            self.goto("settle", t)
        return self._cmd()

    def _give_way(self, a: str) -> None:
        """An actuator held at max_effort whose tension rose beyond it by GIVE_WAY (the other
        fingers squeezing the object against it, the servo still taking up its lag) lets the
        tendon out at the squeeze rate: the limit holds as a torque limit would, rather than
        only stopping the pull."""
        if self.tension.get(a, 0.0) > (1.0 + GIVE_WAY) * self.limit_n:
            self.cmd_travel[a] = max(self.cmd_travel[a] - self.p["squeeze_rate_m_s"] * CONTROL_DT,
                                     self.spec.travel[0])

    def _on_settle(self, batch, contacts, t):
        self._read_servos(batch)
        for a in self.spec.actuators:
            if self.stopped.get(a) == "effort":
                self._give_way(a)
        if self.elapsed(t) >= self.p["settle_s"]:
            st = self.status()
            self.extra.update(position_m=st.position, effort_n=st.effort, stalled=st.stalled,
                              reached_goal=st.reached_goal, touched=sorted(self.touched))
            why = ("stalled on contact at max_effort" if st.stalled else
                   "reached the position" if st.reached_goal else
                   "stopped short of the position without a contact at max_effort")
            self.finish("success", why, t)
        return self._cmd()
