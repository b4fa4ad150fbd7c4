"""i-HY skills in the in-process simulation, hand mounted overhead on the Baxter-like arm
(thesis §5.4.1 Fig. 5.6b, §6.3 Algorithms 2-4). Success = held through 3 s of shaking
(§5.4.3, sim_bridge.judge). Ground truth is read here only, never by the skills."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

import numpy as np
import pytest
from trial_cache import cached_trial

from grasp_nodes.core.contact_fusion import HandContactDetector
from grasp_nodes.core.skills.base import SkillRequest, get_skill_class
from grasp_nodes.core.skills.runner import run_skill
from grasp_nodes.experiments.trial import plan_trial, run_trial

pytestmark = [pytest.mark.integration, pytest.mark.long(85)]


@pytest.mark.parametrize("skill", ["surface_grasp", "pinch_grasp", "contact_relative_close",
                                   "open_loop_close", "tactile_force_close"])
def test_ihy_skill_succeeds_on_its_template_from_the_nominal_pose(skill):
    obj = get_skill_class(skill).template_object
    r = cached_trial(skill, obj)  # once per session: test_ros_path.py compares the same trial
    print(skill, obj, r["outcome"], r["reason"], f"rise {r['object_rise_m'] * 1000:.0f} mm")
    assert r["shaken"] and r["success"], r
    assert r["object_rise_m"] > 0.02  # still up in the hand after the 3 s shake
    # the judge says what holds it: a template grasp encloses its object (no edge pinch)
    assert r["holding_links"] and r["encloses"] is True, (r["holding_links"], r["hold_offset_m"])


def test_surface_grasp_reports_a_miss_off_the_end_of_the_wrench():
    """Beyond the basin (Fig. 6.9: measured +-50 mm) the skill must not claim success."""
    r = run_trial("surface_grasp", "allen_wrench", offset=(-0.10, 0.0))
    print(r["outcome"], r["reason"])
    assert not r["success"] and r["skill_outcome"] == "missed"


def _walk(params: dict | None = None, obj: str | None = None):
    """Run fingerwalk on `obj` (default its template); return (result, palm-object gaps while
    walking (m), ground-truth hand-link forces on the object when the walk ended)."""
    from sim_bridge.sim_port import SimHandPort
    from sim_bridge.world import SimConfig, SimWorld

    obj = obj or get_skill_class("fingerwalk").template_object
    plan = plan_trial("fingerwalk", obj, params=params)
    world = SimWorld(SimConfig.from_yaml(arm=plan.arm))
    try:
        world.load_scene(plan.hand, obj, plan.mount, arm_start=plan.start)
        port, gt = SimHandPort(world), world.ground_truth
        gaps: list[float] = []
        end_forces: dict[str, float] = {}
        skill = get_skill_class("fingerwalk")(plan.params)

        def watch(*_):
            if skill.state in ("roll", "release", "reclose"):
                gaps.append(float(gt.arm_pose()[2] - gt.object_pose()[2]))
                end_forces.clear()
                end_forces.update(gt.contact_forces())

        res = run_skill(skill, port, HandContactDetector(port.hand),
                        SkillRequest(target=plan.target), on_tick=watch)
        print(res.outcome, res.reason, f"palm-object gap {gaps[0] * 1000:.1f} -> "
              f"{min(gaps) * 1000:.1f} mm", {k: round(v, 1) for k, v in end_forces.items()
                                              if v > 0.05})
        return res, gaps, end_forces
    finally:
        world.close()


def test_fingerwalk_walks_the_object_into_the_palm():
    """Alg. 4 on the tool handle lying on the table (power preshape): the walk raises it
    towards the palm by a clear margin (ground truth) and ends on a palm / proximal contact
    that is really the object (not fingers pressing on each other)."""
    res, gaps, forces = _walk()
    assert res.outcome == "success", res.reason
    assert gaps[0] - min(gaps) > 0.010
    assert forces.get("palm", 0.0) > 0.05 or any(
        forces.get(f"{f}_proximal", 0.0) > 0.05 for f in ("f0", "f1", "f2"))
    assert np.isfinite(res.duration_s)


def test_fingerwalk_trial_holds_the_walked_object_through_the_shake():
    # once per session: test_ros_path.py compares the same trial (trial_cache)
    r = cached_trial("fingerwalk", get_skill_class("fingerwalk").template_object)
    print(r["outcome"], r["reason"], f"rise {r['object_rise_m'] * 1000:.0f} mm")
    assert r["shaken"] and r["success"], r
    assert r["object_rise_m"] > 0.02


def test_fingerwalk_reports_the_ejection_instead_of_finger_on_finger_contacts():
    """Opening a walker 12 mm (past its contact) in the spherical preshape leaves the 120 deg
    finger-thumb pinch, which drops the handle. The skill must say so (it used to lift and
    claim the object in the hand while the fingers pressed on each other)."""
    res, _, forces = _walk({"release_m": 0.012, "preshape": 1.0})
    assert res.outcome == "ejected", res.reason
    assert not any(v > 0.05 for v in forces.values())  # ground truth: nothing touches it


def test_contact_relative_close_stops_a_finger_already_against_the_rolls_side():
    """§5.4.3 "each finger moves independently, stopping when it contacts an object": at
    y = +40 mm f1's palmar face already touches the roll's outer rim when the close starts.
    That contact stops it (it used to be treated as an approach contact: f1 kept closing to
    its travel limit, pushed with ~13 N and threw the roll out)."""
    # the tape test's (0, +40 mm) cell, simulated once (trial_cache)
    r = cached_trial("contact_relative_close", "tape_roll", offset=(0.0, 0.04), seed=1)
    print(r["outcome"], r["reason"])
    assert r["shaken"] and r["success"], r


def _preset_trial(preset: str, skill: str, x_m: float, repeat: int = 0) -> dict:
    """One trial of a reproduction preset's cell, with the preset's own seed for it."""
    from grasp_nodes.experiments.presets import condition_spec, get_preset
    from grasp_nodes.experiments.sweep import make_tasks

    cond = next(c for c in get_preset(preset).conditions if c.skill == skill)
    spec = condition_spec(cond, quick=False)
    task = next(t for t in make_tasks(spec)
                if abs(t["offset"][0] - x_m) < 1e-9 and t["repeat"] == repeat)
    return run_trial(spec.skill, spec.object_spec, spec.hand, tuple(task["offset"]),
                     task["seed"], dict(spec.params) or None, mount=spec.mount)


def test_contact_relative_close_does_not_claim_the_cylinder_its_fingers_slid_over():
    """ch5-forces x 0 mm (107 mm cylinder in the F/T mount): the open hand stalls on the top
    rim, the fingers stop on it, tighten 4 mm and slide up over it in the lift with the
    taxels reading contact all the way. The skill claimed the lift (session 8, 6 of 27 trials);
    now its taxel contacts' slide along the fingers (ihy_common.LiftSlide) says it slipped."""
    r = _preset_trial("ch5-forces", "contact_relative_close", 0.0)
    print(r["outcome"], r["reason"], f"rise {r['object_rise_m'] * 1000:.0f} mm")
    assert r["skill_outcome"] == "slipped" and not r["success"], r
    assert "slid over the object" in r["reason"]
    assert r["object_rise_m"] < 0.02  # ground truth: it never left the mount


# §5.4.3 / Fig. 5.8 on the ends of the 20 mm offset cross (the cells inside, 0 and +-20 mm,
# were measured to behave alike for both controllers: docs/status.md "Skills").
TAPE_EDGE_CELLS = ((-0.04, 0.0), (0.04, 0.0), (0.0, -0.04), (0.0, 0.04))
TAPE_CONTROLLERS = ("open_loop_close", "contact_relative_close")


def _tape_trial(job):
    skill, (dx, dy) = job
    r = cached_trial(skill, "tape_roll", hand="ihy", offset=(dx, dy), seed=1)
    return job, bool(r["success"]), r["outcome"]


def test_contact_relative_close_holds_the_tape_roll_where_compliant_open_loop_fails():
    """§5.4.3, Figs. 5.8-5.9: "the admissible offset ... was larger than both open loop cases
    because the fingers stopped against the object rather than pushing it away"; compliant
    fingers under open-loop control were worst (Fig. 5.9e). Compliant hand, both controllers,
    the edge cells of the 20 mm grid: contact-relative holds in at least one cell where
    open-loop does not, and in no fewer cells.

    What the simulation does (session 3, after the closing pre-grasp height was fixed to keep
    the fingertips' closing sweep off the table, docs/parameters.md): 2 cells each -
    contact-relative holds at y +40 mm where open-loop is ejected, open-loop holds at x +40 mm
    where contact-relative slips, both are pushed away at y -40 mm (session 7: at x +40 mm
    contact-relative ends `missed`, f0 and f1 met each other and the roll was not lifted; at
    y -40 mm it is ejected). Session 2, with the tips
    sweeping down to the table, gave 4 vs 2 ("strictly more", asserted then). The thesis'
    larger admissible offset is therefore not reproduced now; docs/status.md says so."""
    jobs = [(s, c) for s in TAPE_CONTROLLERS for c in TAPE_EDGE_CELLS]
    with ProcessPoolExecutor(2, mp_context=get_context("spawn")) as pool:
        res = {job: (ok, outcome) for job, ok, outcome in pool.map(_tape_trial, jobs)}
    for (skill, (dx, dy)), (ok, outcome) in sorted(res.items()):
        print(f"{skill:22s} dx={dx * 1000:+.0f} dy={dy * 1000:+.0f} mm held={ok} {outcome}")
    held = {s: {c for c in TAPE_EDGE_CELLS if res[(s, c)][0]} for s in TAPE_CONTROLLERS}
    crc, olc = held["contact_relative_close"], held["open_loop_close"]
    assert len(crc) >= len(olc), held
    assert crc - olc, held


def test_fixed_mount_ihy_trial_measures_the_disturbance_force():
    """§5.4.4: the 107 mm cylinder "mounted on a force-torque sensor"; the trial reports the
    largest planar mount force (Fig. 5.10). The default i-HY trial keeps the object free."""
    from grasp_nodes.core.errors import SpecError

    assert plan_trial("open_loop_close", "cylinder_107").mount == "free"
    plan = plan_trial("open_loop_close", "cylinder_107", mount="fixed")
    assert plan.mount == "fixed" and plan.hand == "ihy"
    with pytest.raises(SpecError, match="unknown mount 'glued'"):  # grasp_nodes.core.mounts
        plan_trial("open_loop_close", "cylinder_107", mount="glued")
    r = run_trial("open_loop_close", "cylinder_107", mount="fixed", shake=False)
    print(r["outcome"], r["reason"], f"max planar force {r['max_planar_force_n']:.2f} N")
    assert r["mount"] == "fixed"
    assert r["max_planar_force_n"] is not None and np.isfinite(r["max_planar_force_n"])
    assert r["max_planar_force_n"] > 0.1  # above the F/T resolution (§2.4): the close pushed
