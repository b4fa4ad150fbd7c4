"""SDM trials on the "seated" mount (issue #13 part 2): the §2.4 F/T plate without the square
peg, so the tube stands on it by its weight and the plate friction only and a push dislodges it
(sim_bridge.objects.FixedMount(peg=False)). Not a thesis protocol: ch. 2 measured on the peg
(the presets keep it); these trials show what the judge makes of an object that can move.

Measured (session 9, seed 1, tube at the zero position): both skills lift and hold it, and on
the plate the largest planar mount force is 0.3 N, the friction the seated tube can resist
before it slides (test_fixed_mount: it lets go at 0.31 N, mu m g = 0.27 N), against ~5-9 N on
the peg, where the close itself presses on a tube that cannot move (docs/status.md). Both
skills push the tube off its rest pose (> 2 mm or 3 deg: dislodged) before the lift, the
reactive one too (its braking stop after the sensed contact runs on ~3 mm, status.md), and
still grasp it; the judge's reason says so.
"""

from __future__ import annotations

import pytest

from grasp_nodes.core.errors import SpecError
from grasp_nodes.experiments.trial import run_trial

pytestmark = pytest.mark.integration
TUBE = "pvc_tube"  # 48 mm PVC tube (§2.4)
PLATE_FRICTION_N = 0.31  # measured let-go of the seated tube (test_fixed_mount)
F_T_RESOLUTION_N = 0.1  # §2.4 sensor


@pytest.mark.parametrize("skill", ["feed_forward_grasp", "reactive_align_grasp"])
def test_a_seated_tube_at_the_zero_position_is_lifted_and_judged(skill):
    r = run_trial(skill, TUBE, offset=(0.0, 0.0), seed=1, mount="seated")
    print(skill, r["outcome"], r["reason"], r["max_planar_force_n"],
          r["object_displacement_m"])
    assert r["mount"] == "seated"
    assert r["success"] and r["outcome"] == "success", r
    assert r["reason"].startswith("lifted and still held")
    # the plate cannot take more planar force than friction lets the tube resist
    assert r["max_planar_force_n"] <= PLATE_FRICTION_N + F_T_RESOLUTION_N
    # pushed off the plate's rest pose before the lift began, then grasped anyway (§2.4: "some
    # objects might be successfully grasped even if a high enough force is applied to cause
    # motion (e.g. if the object simply slides towards the other finger)")
    assert "dislodged from the seated mount first, at 0 mm of rise" in r["reason"], r


def test_an_unknown_mount_is_refused_before_anything_runs():
    with pytest.raises(SpecError, match="unknown mount 'glued'; mounts: free, fixed, seated"):
        run_trial("feed_forward_grasp", TUBE, mount="glued")
