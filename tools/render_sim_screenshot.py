"""Render docs/img/sim_surface_grasp.png: the README's picture of the hand grasping.

A simulator render (pybullet's CPU TinyRenderer, from sim_bridge's world), NOT a Foxglove
screenshot: Foxglove cannot run on the headless machine this was made on. The scene is the
demo's (i-HY hand on the Baxter-profile arm, allen wrench on the table, `surface_grasp`), run
in-process as `grasp trial surface_grasp --object allen_wrench` runs it; frames are taken as the
fingers close and once the wrench is lifted, from an oblique camera, and put side by side. The
wrench is tinted orange in the render (its configured colour is the hand's dark grey); the dark
box left on the table when the hand lifts is the arm's base link at the world origin.

    .venv/bin/python tools/render_sim_screenshot.py [--out docs/img/sim_surface_grasp.png]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

SKILL, OBJECT, HAND, SEED = "surface_grasp", "allen_wrench", "ihy", 0
WIDTH, HEIGHT = 640, 480


def render_oblique(world, target, distance=0.42, yaw_deg=35.0, pitch_deg=-25.0) -> np.ndarray:
    """RGB [H, W, 3] of the scene from a camera looking at `target` (world xyz, m)."""
    import pybullet as p

    view = p.computeViewMatrixFromYawPitchRoll(
        cameraTargetPosition=list(target), distance=distance, yaw=yaw_deg, pitch=pitch_deg,
        roll=0.0, upAxisIndex=2, physicsClientId=world.client)
    proj = p.computeProjectionMatrixFOV(fov=45.0, aspect=WIDTH / HEIGHT, nearVal=0.02,
                                        farVal=5.0, physicsClientId=world.client)
    _, _, rgba, _, _ = p.getCameraImage(
        WIDTH, HEIGHT, viewMatrix=view, projectionMatrix=proj, shadow=1,
        lightDirection=[0.6, -0.4, 1.0], renderer=p.ER_TINY_RENDERER,
        physicsClientId=world.client)
    return np.asarray(rgba, dtype=np.uint8).reshape(HEIGHT, WIDTH, 4)[:, :, :3].copy()


OBJECT_TINT = (0.85, 0.45, 0.10, 1.0)  # the wrench's own colour is the hand's dark grey


def tint_object(world) -> None:
    """Recolour the object's visuals (render only: collision and physics are untouched)."""
    import pybullet as p

    n = len(p.getVisualShapeData(world.obj.body_id, physicsClientId=world.client))
    for k in range(n):
        p.changeVisualShape(world.obj.body_id, -1, shapeIndex=k, rgbaColor=list(OBJECT_TINT),
                            physicsClientId=world.client)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="docs/img/sim_surface_grasp.png")
    args = ap.parse_args(argv)

    from PIL import Image, ImageDraw

    from grasp_nodes.core.contact_fusion import HandContactDetector
    from grasp_nodes.core.skills.base import SkillRequest, get_skill_class
    from grasp_nodes.core.skills.runner import run_skill
    from grasp_nodes.experiments.trial import plan_trial
    from sim_bridge.judge import TrialJudge
    from sim_bridge.sim_port import SimHandPort
    from sim_bridge.world import SimConfig, SimWorld

    plan = plan_trial(SKILL, OBJECT, HAND, (0.0, 0.0, 0.0), SEED)
    frames: dict[str, np.ndarray] = {}
    with SimWorld(SimConfig.from_yaml(arm=plan.arm)) as world:
        world.load_scene(plan.hand, OBJECT, plan.mount, seed=SEED, arm_start=plan.start)
        gt = world.ground_truth
        tint_object(world)
        focus = gt.object_pose()[:3] + np.array([0.0, 0.0, 0.06])  # the wrench and the palm
        port = SimHandPort(world)
        judge = TrialJudge(world)
        seen_contact = [False]

        def on_tick(*_):
            judge.observe()
            # the first tick on which every finger touches the wrench: "the fingers close"
            if not seen_contact[0] and np.count_nonzero(gt.hand_object_forces() > 0) >= 3:
                seen_contact[0] = True
                frames["closing"] = render_oblique(world, focus)

        result = run_skill(get_skill_class(SKILL)(plan.params), port,
                           HandContactDetector(port.hand), SkillRequest(target=plan.target),
                           on_tick=on_tick)
        held, rise = gt.object_held(), gt.object_rise_m()
        lifted_focus = focus + np.array([0.0, 0.0, max(gt.object_rise_m(), 0.0) * 0.6])
        frames["lifted"] = render_oblique(world, lifted_focus)
    print(f"{SKILL} on {OBJECT}: outcome {result.outcome}, held {held}, "
          f"rise {rise * 1e3:.0f} mm", file=sys.stderr)
    panels = [(k, frames[k]) for k in ("closing", "lifted") if k in frames]
    canvas = Image.new("RGB", (WIDTH * len(panels), HEIGHT + 28), "white")
    draw = ImageDraw.Draw(canvas)
    for i, (name, rgb) in enumerate(panels):
        canvas.paste(Image.fromarray(rgb), (i * WIDTH, 28))
        caption = ("fingers on the wrench" if name == "closing" else
                   f"lifted ({result.outcome})")
        draw.text((i * WIDTH + 8, 8), f"simulator render (pybullet), not Foxglove: {caption}",
                  fill="black")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    canvas.save(out, optimize=True)
    print(out)
    return 0 if held else 1  # a picture of a failed grasp is not the README's picture


if __name__ == "__main__":
    sys.exit(main())
