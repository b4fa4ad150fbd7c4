"""Where the open i-HY hand first touches the §5.4.2 bottle and the §5.4.4 cylinder when it is
lowered at a trial's target: the geometry behind two reproduction differences (docs/status.md,
"Reproduction protocols", session 8).

* Bottle: at the ideal yaw (and ±30°) the open hand reaches the pre-grasp height; at ±60°,
  ±90° and ±120° a fingertip lands on the bottle's top far above it (the open tips are 97 mm
  from the palm centre, the assumed bottle is 305 mm long), which is where the compliant
  hand's 6 failing orientations come from.
* Cylinder 107 mm: wider than the open hand's gap below the palm, so at every offset the open
  hand meets the top rim above the protocol's pre-grasp height.

The test asserts what the simulation does, so a change of the hand or object geometry that
moves these facts shows up here and the report's explanation is revisited. Static poses and
closest-point queries only (no stepping).
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest

from grasp_nodes.experiments.trial import plan_trial
from sim_bridge.world import SimConfig, SimWorld

pytestmark = pytest.mark.integration

START_Z_M = 0.35  # above every object here with the open fingers (reach ~0.1 m)
TOUCH_TOL_M = 2e-4  # as trial._sdm_first_touch
POWER = {"preshape": 0.0}  # presets.POWER_GRASP


def _first_touch(skill: str, obj: str, hand: str, offset, params: dict,
                 mount: str | None) -> tuple[float, float, str]:
    """(target palm z, palm z of the open hand's first touch, touching link) for the trial's
    target (x, y, yaw), lowered straight down by conservative advancement: each step no longer
    than the hand's closest distance to the object, so it never passes through it."""
    plan = plan_trial(skill, obj, hand, offset, 0, params, None, mount)
    with SimWorld(SimConfig.from_yaml(arm=plan.arm)) as world:
        world.load_scene(plan.hand, obj, plan.mount, seed=0, arm_start=plan.start)
        links = {world.hand.link_index[lk.name]: lk.name for lk in world.hand.info().links}
        kw = {"physicsClientId": world.client}
        pose = np.array(plan.target, dtype=float)
        pose[2] = START_Z_M
        for _ in range(500):
            world.arm.set_joint_pose(pose)
            gap, link = min(((cp[8], li) for li in links for cp in p.getClosestPoints(
                world.body, world.obj.body_id, START_Z_M, linkIndexA=li, **kw)),
                default=(START_Z_M, -1))
            if gap <= TOUCH_TOL_M:
                return plan.target[2], float(pose[2]), links.get(link, str(link))
            pose[2] -= gap
    raise AssertionError("the open hand never touched the object")


@pytest.mark.parametrize("yaw_deg", [0, 30, -30, 150, 180])
def test_open_hand_reaches_the_bottles_pregrasp_height_near_the_ideal_yaw(yaw_deg):
    target_z, touch_z, link = _first_touch("open_loop_close", "water_bottle", "ihy",
                                           (0.0, 0.0, math.radians(yaw_deg)), POWER, None)
    assert touch_z <= target_z + 0.002, (target_z, touch_z, link)


@pytest.mark.parametrize("yaw_deg", [60, -60, 90, -90, 120, -120])
def test_open_fingertip_lands_on_the_bottles_top_at_oblique_and_lengthwise_yaws(yaw_deg):
    target_z, touch_z, link = _first_touch("open_loop_close", "water_bottle", "ihy",
                                           (0.0, 0.0, math.radians(yaw_deg)), POWER, None)
    # measured: 0.1825-0.1849 against the target 0.1256, a distal link on the top
    assert touch_z > target_z + 0.04, (target_z, touch_z, link)
    assert link.endswith("_distal"), link


@pytest.mark.parametrize("dx_m", [-0.04, -0.01, 0.0, 0.01, 0.04])
def test_open_hand_meets_the_107mm_cylinders_rim_above_the_pregrasp_height(dx_m):
    target_z, touch_z, link = _first_touch("contact_relative_close", "cylinder_107", "ihy",
                                           (dx_m, 0.0, 0.0), {}, "fixed")
    # measured: 0.191 (x 0) ... 0.245 (x +-40 mm) against the target 0.166
    assert touch_z > target_z + 0.02, (target_z, touch_z, link)
