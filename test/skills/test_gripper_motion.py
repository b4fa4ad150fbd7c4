"""GripperMotion (control_msgs/GripperCommand on the i-HY and the SDM) against scripted tendon
actuators: an
empty close reaches its position, a close onto an object stalls at max_effort once the
contact detector reports the fingers in contact, bad goals are refused with a reason."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grasp_nodes.core.contact_fusion import HandContactState, LinkContactState
from grasp_nodes.core.errors import SkillError
from grasp_nodes.core.hand_description import hand_info
from grasp_nodes.core.hand_port import JointSample, SensorBatch
from grasp_nodes.core.skills import SKILLS, SkillRequest
from grasp_nodes.core.skills.gripper_motion import (
    GripperGoal,
    GripperMotion,
    effort_limit_n,
    gripper_spec,
)

pytestmark = pytest.mark.unit

IHY = hand_info("ihy")
SDM = hand_info("sdm")
DT = 0.01
SERVO_EVERY = 5  # 20 Hz servo samples at the 10 ms tick
K_TENDON = 3000.0  # N/m of travel beyond the contact: object + tendon, scripted


class ScriptedHand:
    """Tendon actuators that follow the command exactly; an actuator's fingers touch an object
    at travel `contact_m[actuator]` (None: never), after which its tension rises by K_TENDON
    per metre. Servo samples report tension as the hand does (i-HY: load = T r_spool)."""

    def __init__(self, hand, contact_m: dict[str, float | None], source: str = "tactile"):
        self.hand, self.spec, self.source = hand, gripper_spec(hand), source
        self.contact_m = contact_m
        self.travel = dict.fromkeys(self.spec.actuators, 0.0)

    def tension(self, a: str) -> float:
        c = self.contact_m[a]
        return 0.0 if c is None or self.travel[a] <= c else K_TENDON * (self.travel[a] - c)

    def batch(self, k: int) -> SensorBatch:
        servos = []
        if k % SERVO_EVERY == 0:
            names = tuple(self.spec.actuators)
            servos = [JointSample(names, k * DT, np.array([self.travel[a] for a in names]),
                                  np.array([self.tension(a) / self.spec.tension_per_effort
                                            for a in names]))]
        return SensorBatch(k, k * DT, servos=servos, arm_pose=np.zeros(4))

    def contacts(self, k: int) -> HandContactState:
        links = {}
        for link in self.hand.links:
            a = next((a for a, fs in self.spec.actuators.items() if link.finger in fs), None)
            c = self.contact_m.get(a) if a else None
            touching = c is not None and link.index == 1 and self.travel[a] > c
            links[link.name] = LinkContactState(
                link.name, touching, frozenset({self.source}) if touching else frozenset())
        return HandContactState(k, k * DT, links)

    def apply(self, cmd) -> None:
        if cmd.hand.mode == "position":
            self.travel.update(cmd.hand.setpoints)


def run(goal: GripperGoal, hand: ScriptedHand, ticks: int = 3000) -> GripperMotion:
    motion = GripperMotion(goal)
    motion.start(SkillRequest(), hand.hand, 0.0)
    for k in range(ticks):
        hand.apply(motion.tick(hand.batch(k), hand.contacts(k), k * DT))
        if motion.done:
            return motion
    raise AssertionError(f"no end after {ticks} ticks: state {motion.state}")


def ihy(**contact: float | None) -> ScriptedHand:
    return ScriptedHand(IHY, {f"{f}_tendon": contact.get(f) for f in IHY.fingers})


def test_an_empty_close_reaches_its_position():
    motion = run(GripperGoal(0.02, 0.0), ihy())
    st = motion.status()
    assert motion.result.outcome == "success"
    assert st.reached_goal and not st.stalled
    assert st.position == pytest.approx(0.02, abs=1e-9)
    assert motion.extra["stopped"] == dict.fromkeys(IHY.actuators, "target")


def test_a_close_on_an_object_stalls_at_max_effort():
    motion = run(GripperGoal(0.045, 15.0), ihy(f0=0.010, f1=0.012, f2=0.011))
    st = motion.status()
    assert st.stalled and not st.reached_goal
    assert motion.extra["stopped"] == dict.fromkeys(IHY.actuators, "effort")
    # stopped at the limit: one squeeze step per tick, a servo sample every 5 ticks
    assert 15.0 <= st.effort <= 15.0 + K_TENDON * 0.002 * DT * SERVO_EVERY + 1e-9
    # each finger stopped 15 N / K_TENDON = 5 mm past its contact (10-12 mm)
    assert 0.015 <= st.position <= 0.017 + 0.001


def test_one_finger_on_the_object_stalls_the_close_others_reach():
    motion = run(GripperGoal(0.03, 10.0), ihy(f0=0.01))
    st = motion.status()
    assert st.stalled and not st.reached_goal
    assert motion.extra["stopped"] == {"f0_tendon": "effort", "f1_tendon": "target",
                                       "f2_tendon": "target"}


def test_opening_reaches_zero():
    hand = ihy()
    hand.travel = dict.fromkeys(IHY.actuators, 0.03)
    st = run(GripperGoal(0.0, 0.0), hand).status()
    assert st.reached_goal and st.position == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("goal, needle", [
    (GripperGoal(0.05, 1.0), "closure range"),
    (GripperGoal(-0.001, 1.0), "closure range"),
    (GripperGoal(math.nan, 1.0), "finite"),
    (GripperGoal(0.01, math.inf), "finite"),
    (GripperGoal(0.01, -1.0), "max_effort"),
    (GripperGoal(0.01, 1000.0), "max_effort"),
])
def test_bad_goals_are_refused(goal, needle):
    with pytest.raises(SkillError, match=needle):
        GripperMotion(goal).check(IHY)


def test_hands_without_tendon_actuators_are_refused():
    with pytest.raises(SkillError, match="tendon actuators"):
        GripperMotion(GripperGoal(0.01, 1.0)).check(hand_info("test_finger"))


def test_sdm_one_spool_for_four_fingers_stalls_on_a_piezo_contact():
    spec = gripper_spec(SDM)
    assert spec.actuators == {"tendon": SDM.fingers}
    assert spec.travel[1] == pytest.approx(0.008 * 1.9 + 0.005 * 1.6 + 80.0 / 4000.0)
    assert spec.effort_cap_n == 80.0
    # the SDM's contacts come from its piezo pads (§2.2): any detector source counts
    motion = run(GripperGoal(spec.travel[1], 40.0), ScriptedHand(SDM, {"tendon": 0.015},
                                                                  source="piezo"))
    st = motion.status()
    assert st.stalled and not st.reached_goal and st.effort >= 40.0
    st = run(GripperGoal(0.01, 0.0), ScriptedHand(SDM, {"tendon": None})).status()
    assert st.reached_goal and not st.stalled


def test_zero_effort_means_the_servo_limit_and_it_is_not_a_skill():
    assert effort_limit_n(IHY) == pytest.approx(0.9 * 1.2 / 0.01)
    motion = GripperMotion(GripperGoal(0.01, 0.0))
    motion.start(SkillRequest(), IHY, 0.0)
    assert motion.limit_n == pytest.approx(effort_limit_n(IHY))
    assert "gripper_command" not in SKILLS  # a motion of the executor, not a grasping skill


def test_cancel_ends_it_aborted():
    motion = GripperMotion(GripperGoal(0.02, 0.0))
    motion.start(SkillRequest(), IHY, 0.0)
    motion.cancel("cancelled", 0.1)
    assert motion.done and motion.result.outcome == "aborted"
