"""Every grasping skill on ordinary objects of its class that are not its template (issue #18,
thesis §6.1-6.2: a skill is a template grasp plus the space of variation around it), from the
nominal pose, in-process. Success = the judge's verdict (lifted and held; i-HY: through the
3 s shake). The objects differ in shape, size, mass and yaw from the templates; none of them
is named by a skill. Rates over sampled objects are the generality benchmark's job
(`grasp generality`, docs/status.md), not this test's."""

from __future__ import annotations

import pytest

from grasp_nodes.experiments.trial import run_trial

pytestmark = pytest.mark.integration

CLASS_OBJECTS = {
    # §6.3.1: lying on the surface, wider than a finger, a few mm up to a finger length tall
    "surface_grasp": ["box:x=0.10,y=0.02,z=0.012,mass=0.1",
                      "box:x=0.08,y=0.05,z=0.015,mass=0.15",
                      "box:x=0.12,y=0.03,z=0.02,mass=0.2,yaw=0.5",
                      "cylinder:r=0.025,h=0.015,mass=0.05"],
    # §6.3.2: narrower than a finger
    "pinch_grasp": ["box:x=0.015,y=0.05,z=0.02,mass=0.03",
                    "cylinder:r=0.005,h=0.04,mass=0.01",
                    "sphere:r=0.009,mass=0.02",
                    "box:x=0.06,y=0.015,z=0.015,mass=0.03,yaw=0.3"],
    # §5.4: fits inside the open hand
    "contact_relative_close": ["box:x=0.05,y=0.05,z=0.05,mass=0.2",
                               "box:x=0.03,y=0.1,z=0.04",
                               "box:x=0.04,y=0.09,z=0.03,mass=0.1",
                               "cylinder:r=0.04,h=0.03,mass=0.1"],
    "open_loop_close": ["box:x=0.05,y=0.05,z=0.05,mass=0.2",
                        "box:x=0.03,y=0.1,z=0.04",
                        "box:x=0.04,y=0.09,z=0.03,mass=0.1",
                        "cylinder:r=0.04,h=0.03,mass=0.1"],
    "tactile_force_close": ["box:x=0.05,y=0.05,z=0.05,mass=0.2",
                            "box:x=0.03,y=0.1,z=0.04",
                            "box:x=0.04,y=0.09,z=0.03,mass=0.1",
                            "cylinder:r=0.04,h=0.03,mass=0.1"],
    # §6.3.3: a three-finger grasp takes them and their profile does not block the walker.
    # What these exercise today: objects ~65 mm wide or more, which the first three-finger
    # close already takes on the proximal links (Alg. 4's until-condition at once), then the
    # lift; no object narrower than that is walked in (docs/status.md, issue #18)
    "fingerwalk": ["box:x=0.0738,y=0.069,z=0.0703,mass=0.04,mu=0.79",
                   "box:x=0.0786,y=0.0747,z=0.0751,mass=0.07,mu=0.46,yaw=1.487",
                   "box:x=0.075,y=0.065,z=0.1,mass=0.15,mu=0.5,yaw=0.4",
                   "cylinder:r=0.0384,h=0.11,mass=0.344,mu=0.4,yaw=1.951"],
    # §2.4: what the 100 mm grasper takes, standing on the F/T mount
    "reactive_align_grasp": ["cylinder:r=0.03,h=0.15,mass=0.15",
                             "box:x=0.06,y=0.04,z=0.15,mass=0.2",
                             "box:x=0.07,y=0.07,z=0.12,mass=0.3,yaw=0.4",
                             "cylinder:r=0.018,h=0.12,mass=0.08"],
    "feed_forward_grasp": ["cylinder:r=0.03,h=0.15,mass=0.15",
                           "box:x=0.06,y=0.04,z=0.15,mass=0.2",
                           "box:x=0.07,y=0.07,z=0.12,mass=0.3,yaw=0.4",
                           "cylinder:r=0.018,h=0.12,mass=0.08"],
}
CASES = [(skill, obj) for skill, objs in CLASS_OBJECTS.items() for obj in objs]


@pytest.mark.parametrize("case", CASES, ids=[f"{s}-{o.split(',')[0]}" for s, o in CASES])
def test_skill_takes_a_non_template_object_of_its_class(case):
    skill, obj = case
    r = run_trial(skill, obj)
    print(case, r["outcome"], r["reason"])
    assert r["success"], r
