"""Where the SDM hand's distal links can reach a round object at the close (issue #18).

Mechanism (traced, docs/generality/sdm_round_objects/README.md): both SDM skills close at the
§2.4 zero position, "the point at which the hand contacts the object without any deflection"
(feed-forward at the target; reactive after §2.3 step g "approaches until proximal contact").
On a round object the first touch is the four splayed proximal links, so at the close every
proximal link is already blocked at its rest splay (35 deg) and only the distal joints turn.
With the proximal blocked, a distal joint turns until its spring balances the tendon:
theta_max = (T_max / n_fingers) r_d / k_d (sim_bridge.hands.sdm_hand.actuate; 0.5 rad at the
80 N motor limit). If the distal link at theta_max still misses the object, the grasp is the
four proximal contacts alone, on the near hemisphere, their normals tilted 35 deg towards the
open side: nothing holds the object from the far side (non-enveloping).

A sphere's section in the finger planes (the pairs sit +-finger_spacing_z/2 from the palm
centre, which is at the object's mid-height) is smaller than its radius, and its contacts there
push it along z as well: lifted, the upper pair rides over the crown and the sphere drops. A
standing cylinder (the control) has its full radius in both planes and horizontal normals: it
slides a few mm out along the proximals and the distals catch it, so its hold does not need
the distal reach at the close.

`probe` measures, on the simulated hand's real shape (pybullet closest points, no stepping),
the distal gap at theta_max and the distal turn at which it first touches; `smallest_reached`
bisects the smallest sphere whose section the distals reach: the class bound of
config/object_classes.yaml sdm_grasper.shape_min_m.sphere.

Run: python -m grasp_nodes.experiments.sdm_reach  (the reach table; --trials: nominal trials
across diameter x mass x mu; --trace SPEC: one trial's close, contact by contact)
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

import numpy as np

from grasp_nodes.core.hand_description import load_hand_description

HAND = "sdm"
TURN_STEP_RAD = math.radians(0.5)  # scan resolution of the distal turn at first touch
MAX_TURN_RAD = math.radians(90.0)


def distal_swing_limit(hand: str = HAND) -> float:
    """Distal turn (rad) at which its spring balances the tendon at the motor limit, the
    proximal blocked: (T_max / n) r_d / k_d (the pulley tree splits T equally, Fig. 1.3)."""
    d = load_hand_description(hand)
    k = d.mechanics
    return k["max_tension_n"] / len(d.fingers) * k["distal_pulley_r_m"] / k["distal_k_nm_per_rad"]


@dataclass(frozen=True)
class ReachProbe:
    """One object at the zero position: standoff, the distal gap at the swing limit, and the
    distal turn at which the distal links first touch it (None: not within 90 deg)."""

    spec: str
    standoff_m: float  # palm to object centre along the approach
    swing_limit_rad: float
    gap_at_limit_m: float  # smallest distal-object distance at the swing limit (<= 0: reached)
    touch_turn_rad: float | None
    touch_latitude_m: float  # where the distal meets it at the limit: + = past the centre

    @property
    def reached(self) -> bool:
        return self.gap_at_limit_m <= 0.0


def probe(spec: str, hand: str = HAND) -> ReachProbe:
    """Place the open hand at the zero position (trial.zero_pose, ground truth, as in
    `grasp trial`), keep the proximals at rest (blocked by the first touch) and turn every
    distal joint; distances from pybullet's closest points on the hand's own links."""
    import pybullet as p  # the simulator only where a probe runs

    from grasp_nodes.experiments.trial import default_mount, zero_pose
    from sim_bridge.world import SimConfig
    from sim_bridge.world_pool import trial_world

    limit = distal_swing_limit(hand)
    with trial_world(SimConfig.from_yaml(arm="wam")) as w:
        w.load_scene(hand, spec, default_mount(hand), seed=0)
        zero = zero_pose(w, hand)
        h, kw = w.hand, {"physicsClientId": w.client}
        centre = np.array(p.getBasePositionAndOrientation(w.obj.body_id, **kw)[0])

        def nearest(turn: float) -> tuple[float, np.ndarray]:
            for f in h.fingers:
                p.resetJointState(h.body, h.joint_index[f"{f}_distal_joint"], turn, **kw)
            best = (math.inf, centre)
            for f in h.fingers:
                for c in p.getClosestPoints(h.body, w.obj.body_id, 0.3,
                                            linkIndexA=h.link_index[f"{f}_distal"], **kw):
                    if c[8] < best[0]:
                        best = (c[8], np.array(c[6]))
            return best

        gap, point = nearest(limit)
        touch = None
        for turn in np.arange(0.0, MAX_TURN_RAD + 1e-9, TURN_STEP_RAD):
            if nearest(float(turn))[0] <= 0.0:
                touch = float(turn)
                break
    return ReachProbe(spec, float(centre[1] - zero[1]), limit, float(gap), touch,
                      float(point[1] - centre[1]))


def smallest_reached(shape: str = "sphere", lo_m: float = 0.03, hi_m: float = 0.05,
                     tol_m: float = 2e-4, hand: str = HAND, extra: str = "") -> float:
    """Smallest radius (m) of `shape` whose section the distals reach at the swing limit
    (bisection on the gap, which shrinks as the radius grows)."""
    def reached(r: float) -> bool:
        return probe(f"{shape}:r={r:.5f}{extra}", hand).reached

    if reached(lo_m) or not reached(hi_m):
        raise ValueError(f"{shape}: the reach edge is not inside [{lo_m}, {hi_m}] m")
    while hi_m - lo_m > tol_m:
        mid = (lo_m + hi_m) / 2
        lo_m, hi_m = (lo_m, mid) if reached(mid) else (mid, hi_m)
    return hi_m


def trial_sweep(diameters_mm, mus, mass_kg: float, skills, shape: str = "sphere",
                extra: str = "") -> list[dict]:
    """Nominal-pose trials (`grasp trial`'s in-process path) of `shape` across diameters and
    friction at one mass: whether the hold follows the distal reach."""
    from grasp_nodes.experiments.trial import run_trial

    rows = []
    for d in diameters_mm:
        spec0 = f"{shape}:r={d / 2000:.5f}{extra}"
        reach = probe(spec0)
        for mu in mus:
            for skill in skills:
                res = run_trial(skill, f"{spec0},mass={mass_kg:g},mu={mu:g}")
                rows.append({"shape": shape, "d_mm": d, "mu": mu, "mass_kg": mass_kg,
                             "skill": skill, "reached": reach.reached,
                             "gap_mm": round(reach.gap_at_limit_m * 1e3, 1),
                             "outcome": res["outcome"]})
                print(f"{shape} {d:5.1f} mm mu {mu:.2f} {mass_kg * 1e3:.0f} g {skill:22s} "
                      f"gap {reach.gap_at_limit_m * 1e3:+5.1f} mm -> {res['outcome']}",
                      flush=True)
    return rows


def trace_close(skill: str, spec: str, every: int = 20, seed: int = 0) -> dict:
    """One nominal trial, printing every `every` ticks of close_and_lift: the proximal /
    distal joint angles (deg from rest), each distal link's distance to the object (mm, <= 0
    touching) and every contact point relative to the object's centre (y + = past the centre,
    away from the palm; z + = up) with its normal force (N). Returns the trial's judged outcome
    (`grasp trial`'s in-process path: run_trial, shake included)."""
    import pybullet as p  # the simulator only where a trace runs

    from grasp_nodes.experiments.trial import run_trial

    ticks = [0]

    def watch(world, skill_obj, _contacts) -> None:
        ticks[0] += 1
        if ticks[0] % every or skill_obj.state != "close_and_lift":
            return
        h, kw, truth = world.hand, {"physicsClientId": world.client}, world.ground_truth
        joints = [f"{f}_{seg}_joint" for seg in ("proximal", "distal") for f in h.fingers]
        names = {v: n for n, v in h.link_index.items()}
        centre, palm = np.array(truth.object_pose()[:3]), truth.arm_pose()
        q = np.degrees(h.joint_states(joints)[0])
        gaps = [min((c[8] for c in p.getClosestPoints(
            world.body, world.obj.body_id, 0.2, linkIndexA=h.link_index[f"{f}_distal"],
            **kw)), default=math.inf) * 1e3 for f in h.fingers]
        pts = sorted(f"{names.get(c[3], c[3])}:y{(c[6][1] - centre[1]) * 1e3:+.0f}"
                     f"z{(c[6][2] - centre[2]) * 1e3:+.0f}N{c[9]:.1f}"
                     for c in p.getContactPoints(world.body, world.obj.body_id, **kw))
        n = len(h.fingers)
        print(f"{ticks[0]:4d} object z {centre[2] * 1e3:.1f} mm, palm->centre "
              f"{(centre[1] - palm[1]) * 1e3:.1f} mm; proximal {np.round(q[:n], 1)} distal "
              f"{np.round(q[n:], 1)} deg; distal gaps {np.round(gaps, 1)} mm; "
              f"tension {h.tension:.0f} N\n      {' '.join(pts)}")

    record = run_trial(skill, spec, HAND, seed=seed, watch=watch)
    verdict = {k: record[k] for k in ("outcome", "success", "reason") if k in record}
    print("verdict", verdict)
    return verdict


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--diameters-mm", default="80,82,84,86,88,89,90,92,94,96,98,100")
    ap.add_argument("--height-m", type=float, default=0.15, help="cylinder height")
    ap.add_argument("--trials", action="store_true",
                    help="also run nominal trials on each diameter, mass and friction")
    ap.add_argument("--mus", default="0.3,0.9")
    ap.add_argument("--masses-kg", default="0.1")
    ap.add_argument("--skills", default="feed_forward_grasp,reactive_align_grasp")
    ap.add_argument("--shapes", default="sphere,cylinder")
    ap.add_argument("--trace", metavar="SPEC", help="trace one nominal trial's close instead")
    ap.add_argument("--every", type=int, default=20, help="--trace: print every N ticks")
    args = ap.parse_args(argv)
    if args.trace:
        for skill in args.skills.split(","):
            print(f"== {skill} {args.trace}")
            trace_close(skill, args.trace, args.every)
        return 0
    if args.trials:
        ds = [float(v) for v in args.diameters_mm.split(",")]
        mus = [float(v) for v in args.mus.split(",")]
        for shape in args.shapes.split(","):
            extra = f",h={args.height_m:g}" if shape == "cylinder" else ""
            for m in (float(v) for v in args.masses_kg.split(",")):
                trial_sweep(ds, mus, m, args.skills.split(","), shape, extra)
        return 0
    print(f"distal swing limit {math.degrees(distal_swing_limit()):.1f} deg (proximal blocked)")
    print("shape     d mm  standoff mm  gap@limit mm  distal touches at  contact y past centre")
    for shape, extra in (("sphere", ""), ("cylinder", f",h={args.height_m:g}")):
        for d in (float(v) for v in args.diameters_mm.split(",")):
            r = probe(f"{shape}:r={d / 2000:.5f}{extra}")
            turn = "-" if r.touch_turn_rad is None else f"{math.degrees(r.touch_turn_rad):.1f} deg"
            print(f"{shape:9s} {d:5.1f}  {r.standoff_m * 1e3:10.1f}  {r.gap_at_limit_m * 1e3:12.1f}"
                  f"  {turn:>17s}  {r.touch_latitude_m * 1e3:+.1f} mm")
        r_min = smallest_reached(shape, 0.03, 0.05, extra=extra)
        print(f"{shape}: smallest reached at the close: {2 * r_min * 1e3:.1f} mm across")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
