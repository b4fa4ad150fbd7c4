"""SDM skills on round objects (issue #18): the distal reach at the §2.4 zero position bounds
the spheres the 100 mm grasper takes (grasp_nodes.experiments.sdm_reach, config/object_classes
sdm_grasper.shape_min_m.sphere, docs/generality/sdm_round_objects/README.md)."""

from __future__ import annotations

import pytest

from grasp_nodes.core.object_classes import class_for_skill
from grasp_nodes.experiments import sdm_reach
from grasp_nodes.experiments.trial import run_trial

pytestmark = pytest.mark.integration


def test_the_class_bound_is_the_probed_distal_reach():
    """The sphere minimum in the class file is the mechanism's number, recomputed from the
    hand description and the simulated links (a changed hand moves it: update the class)."""
    bound = class_for_skill("feed_forward_grasp").shape_min["sphere"].lo
    r_min = sdm_reach.smallest_reached("sphere", 0.03, 0.05)
    assert abs(2 * r_min - bound) <= 1e-3, (2 * r_min, bound)
    # the control: a standing cylinder's full section is reached from a smaller diameter
    assert 2 * sdm_reach.smallest_reached("cylinder", 0.03, 0.05, extra=",h=0.15") < bound


def test_a_sphere_below_the_bound_drops_out_and_one_above_is_enveloped():
    """Two spheres that are not among the benchmark's objects, same mass and friction
    (400 g, mu 0.6; docs/generality/sdm_round_objects: the 84 and 94 mm cells of its sweep).
    84 mm: the distals stop 3.7 mm short at the close, the sphere is lost in the lift; 94 mm:
    the distals reach past its centre and it is lifted, held by them. Feed-forward closes
    exactly at the zero position (no sensing), where the reactive grasp's close also starts."""
    small, large = "sphere:r=0.042,mass=0.4,mu=0.6", "sphere:r=0.047,mass=0.4,mu=0.6"
    assert not sdm_reach.probe(small).reached and sdm_reach.probe(large).reached
    lost = run_trial("feed_forward_grasp", small)
    held = run_trial("feed_forward_grasp", large)
    assert lost["outcome"] == "slipped", lost
    assert held["success"], held
    assert all(link in held["holding_links"] for link in ("f0_distal", "f2_distal")), held
