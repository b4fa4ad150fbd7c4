"""The squeeze the SDM close puts on an object: the F_grip of the class' friction limit (#18).

The SDM power payload of config/object_classes.yaml is friction-limited, m_max(mu) =
mu F_grip / g (`hands.sdm.payload_kg.power.friction_grip_n`): whatever holds the object
against gravity is friction at the links, at most mu times the normal forces the close
presses with. F_grip is measured here, not fitted to which trials held: one nominal trial
(the §2.4 zero position, `grasp trial`'s in-process path) per object, and while the object is
lifted and still in the hand, the sum of the pybullet normal forces of every hand-object
contact, each tick. The figure per object is the median of that sum over the held ticks of
the lift; the class takes the lowest over its probe objects (conservative).

The probe objects are not benchmark objects (the generality sampler draws its own): light
and grippy (0.2 kg, mu 0.9) so they are held whatever F is, at sizes the class spans. Checked
against the friction sweep (docs/generality/sdm_round_objects/sweep_friction_limit.txt): the
96 mm cylinder's 8.1 N gives 249 / 332 / 415 g at mu 0.3 / 0.4 / 0.5, where 250 / 350 / 400 g
were the heaviest held; the 96 mm sphere's 10.0 N 305 / 406 g, where 300 / 400 g held.

Run: python -m grasp_nodes.experiments.sdm_grip_force [--skill S] [SPEC ...]
"""

from __future__ import annotations

import argparse
import statistics
from dataclasses import dataclass

import numpy as np

HAND = "sdm"
# Sizes across the class (config/object_classes.yaml sdm_grasper: 20-100 mm across the palm):
# standing cylinders 80-100 mm, spheres inside the distal reach (shape_min_m.sphere 88.4 mm)
# to 100 mm, square and flat blocks. The squeeze falls with the size (the links meet a bigger
# object nearer their rest splay, their springs less wound): the lowest is at the grasper width.
PROBE_OBJECTS = (
    "cylinder:r=0.04,h=0.15,mass=0.2,mu=0.9",
    "cylinder:r=0.045,h=0.15,mass=0.2,mu=0.9",
    "cylinder:r=0.048,h=0.15,mass=0.2,mu=0.9",
    "cylinder:r=0.05,h=0.15,mass=0.2,mu=0.9",
    "sphere:r=0.046,mass=0.2,mu=0.9",
    "sphere:r=0.048,mass=0.2,mu=0.9",
    "sphere:r=0.05,mass=0.2,mu=0.9",
    "box:x=0.06,y=0.06,z=0.15,mass=0.2,mu=0.9",
    "box:x=0.1,y=0.09,z=0.15,mass=0.2,mu=0.9",
    "box:x=0.04,y=0.1,z=0.15,mass=0.2,mu=0.9",
)
HELD_RISE_M = 0.03  # a tick counts once the object has risen this far with the palm
G = 9.81


@dataclass(frozen=True)
class GripForce:
    """One object's squeeze in a held lift."""

    spec: str
    skill: str
    outcome: str
    held_ticks: int
    sum_normal_n: float  # median over the held ticks of the summed contact normal forces
    contacts: int  # hand-object contact points at the last held tick

    def m_max_kg(self, mu: float) -> float:
        return mu * self.sum_normal_n / G


def measure(spec: str, skill: str = "feed_forward_grasp", seed: int = 0) -> GripForce:
    """Run one nominal trial of `skill` on `spec` and sum the contact normals while held."""
    import pybullet as p  # the simulator only where a measurement runs

    from grasp_nodes.experiments.trial import run_trial

    sums: list[float] = []
    last_contacts = [0]
    z0: list[float] = []

    def watch(world, skill_obj, _contacts) -> None:
        z = float(np.asarray(world.ground_truth.object_pose())[2])
        if not z0:
            z0.append(z)
        if skill_obj.state != "close_and_lift" or z - z0[0] < HELD_RISE_M:
            return
        cps = p.getContactPoints(world.body, world.obj.body_id, physicsClientId=world.client)
        if cps:  # contact normal force is field 9 of a pybullet contact point
            sums.append(float(sum(c[9] for c in cps)))
            last_contacts[0] = len(cps)

    record = run_trial(skill, spec, HAND, seed=seed, watch=watch)
    return GripForce(spec, skill, str(record["outcome"]), len(sums),
                     statistics.median(sums) if sums else 0.0, last_contacts[0])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("specs", nargs="*", default=list(PROBE_OBJECTS))
    ap.add_argument("--skill", default="feed_forward_grasp")
    args = ap.parse_args(argv)
    rows = []
    for spec in args.specs:
        r = measure(spec, args.skill)
        rows.append(r)
        print(f"{args.skill} {spec}: {r.outcome}, {r.held_ticks} held ticks, sum of normals "
              f"{r.sum_normal_n:.2f} N over {r.contacts} contacts -> m_max {r.m_max_kg(0.3):.3f}"
              f" kg at mu 0.3", flush=True)
    held = [r for r in rows if r.outcome == "success" and r.held_ticks]
    if held:
        low = min(held, key=lambda r: r.sum_normal_n)
        print(f"lowest: {low.sum_normal_n:.2f} N ({low.spec})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
