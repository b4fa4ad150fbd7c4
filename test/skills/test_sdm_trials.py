"""SDM-hand trials in the in-process simulation (thesis §2.3-2.6), fixed F/T mount."""

from __future__ import annotations

import pytest

from grasp_nodes.cli.main import main
from grasp_nodes.core.errors import SkillError
from grasp_nodes.experiments.trial import run_trial

pytestmark = pytest.mark.integration
TUBE = "pvc_tube"  # 48 mm PVC tube (§2.4)


# From the zero position both skills lift the tube: test_sdm_basin.py asserts it on its grid's
# (0, 0) cell, the same trial (seed 1), instead of running it a second time.


@pytest.mark.parametrize("offset", [(0.0, 0.04), (0.08, 0.04)])
def test_reactive_alignment_pushes_far_less_than_feed_forward(offset):
    """§2.6: reactive 3-5 N; feed-forward > double that over large regions: where the believed
    position lies beyond the zero position (dy > 0) the blind move drives the hand into the
    object, the reactive one stops at contact. (Elsewhere both forces come from the close
    itself, ~5-9 N here at 80 N of tendon tension: docs/status.md.)"""
    ff = run_trial("feed_forward_grasp", TUBE, offset=offset, seed=1)
    ra = run_trial("reactive_align_grasp", TUBE, offset=offset, seed=1)
    print(offset, "ff", ff["outcome"], ff["max_planar_force_n"], "ra", ra["outcome"],
          ra["max_planar_force_n"])
    assert ra["success"], ra
    assert ra["max_planar_force_n"] < 0.5 * ff["max_planar_force_n"]


def test_trial_rejects_bad_input():
    with pytest.raises(SkillError, match="unknown skill"):
        run_trial("nope", TUBE)
    with pytest.raises(SkillError, match="no parameter"):
        run_trial("feed_forward_grasp", TUBE, params={"bogus": 1})
    with pytest.raises(SkillError, match="runs on"):
        run_trial("feed_forward_grasp", TUBE, hand="ihy")
    assert main(["trial", "feed_forward_grasp", "--object", TUBE, "--offset", "x,1"]) == 2
    assert main(["trial", "nope", "--object", TUBE]) == 2
