"""The §6.3 skills' contact sources: Algorithms 2-3 sense "through tactile sensing and joint
deflection", so surface_grasp and pinch_grasp count a distal-deflection contact by default;
Algorithm 4 (fingerwalk) and the §5.4 closes sense by taxels only. No simulation: a scripted
detector reports a deflection-only contact once the palm is low enough."""

from __future__ import annotations

import numpy as np
import pytest

from grasp_nodes.core.contact_fusion import HandContactState, LinkContactState
from grasp_nodes.core.hand_description import hand_info
from grasp_nodes.core.hand_port import SensorBatch
from grasp_nodes.core.skills import SkillRequest, make_skill
from grasp_nodes.core.skills.ihy_common import DEFLECTION, trusted_sources

pytestmark = pytest.mark.unit

IHY = hand_info("ihy")
START = np.array([0.0, -0.1, 0.12, 0.0])  # the pre-grasp pose: the approach has no distance
SURFACE_Z = 0.09  # palm height at which the scripted fingertips meet the table


class Arm:
    """Palm pose that moves towards its commanded target at the commanded speed (10 ms
    ticks), with its measured velocity (a guarded move at rest short of its goal stalls)."""

    def __init__(self) -> None:
        self.pose, self.vel, self.k = START.copy(), np.zeros(4), 0

    def read(self) -> SensorBatch:
        return SensorBatch(self.k, self.k * 0.01, arm_pose=self.pose.copy(),
                           arm_velocity=self.vel.copy())

    def send(self, cmd) -> None:
        self.vel[:] = 0.0
        if cmd.arm.mode == "position":
            d = np.asarray(cmd.arm.target[:3], float) - self.pose[:3]
            n = float(np.linalg.norm(d))
            if n > 0:
                step = d / n * min(n, (cmd.arm.max_speed or 0.05) * 0.01)
                self.pose[:3] += step
                self.vel[:3] = step / 0.01
        self.k += 1


def deflection_only(batch: SensorBatch) -> HandContactState:
    """Every distal link reads contact by deflection alone (no taxel) below SURFACE_Z: the
    flexure's blind spot of §6.3."""
    low = batch.arm_pose[2] <= SURFACE_Z
    links = {lk.name: LinkContactState(lk.name, low and lk.index == 1,
                                       frozenset({DEFLECTION}) if low and lk.index == 1
                                       else frozenset())
             for lk in IHY.links}
    return HandContactState(batch.tick, batch.t, links)


def descend(skill_name: str, params: dict | None = None):
    """Tick the skill until its guarded descent ends; (skill, palm z at that moment)."""
    sk, arm = make_skill(skill_name, params), Arm()
    sk.start(SkillRequest(target=tuple(START)), IHY, 0.0)
    for _ in range(3000):
        batch = arm.read()
        cmd = sk.tick(batch, deflection_only(batch), batch.t)
        if sk.done or (sk.state != "descend" and any(s == "descend" for _, s in sk.trace)):
            return sk, float(batch.arm_pose[2])
        arm.send(cmd)
    raise AssertionError(f"{skill_name}: the descent never ended (state {sk.state})")


@pytest.mark.parametrize("skill_name", ["surface_grasp", "pinch_grasp"])
def test_alg_2_3_guarded_move_stops_on_a_deflection_contact_by_default(skill_name):
    sk, z = descend(skill_name)
    assert sk.extra.get("surface_contact"), sk.result
    assert set(sk.extra["surface_contact"]) == {lk.name for lk in IHY.links if lk.index == 1}
    assert z == pytest.approx(SURFACE_Z, abs=0.0005)  # stopped at the touch (0.2 mm/tick)
    # taxels only: the same deflection contact is not seen and the descent runs on
    sk, z = descend(skill_name, {"use_deflection": 0.0})
    assert sk.done and sk.result.outcome == "missed"
    assert "no contact with the supporting surface" in sk.result.reason
    assert z < SURFACE_Z - 0.01


def test_taxel_only_skills_keep_deflection_off():
    """Alg. 4 and §6.3.3 name tactile sensing only; §5.4.1 detects with the taxels."""
    for name in ("fingerwalk", "contact_relative_close", "tactile_force_close"):
        assert DEFLECTION not in trusted_sources(make_skill(name).p), name
    for name in ("surface_grasp", "pinch_grasp"):
        assert DEFLECTION in trusted_sources(make_skill(name).p), name
