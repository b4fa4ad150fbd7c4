"""Identity fingerprint of the simulation: a refactor or speed-up must leave it unchanged.

Prints one SHA-256 (16 hex digits) per in-process trial record (JSON, wall-clock fields left
out) and per scene of raw sensor output (every SensorBatch of 250 lockstep ticks with a fixed
arm and hand command script, plus the ground truth at the end), then one over all of them.
Lockstep physics and seeded scenes make both deterministic, so the same tree prints the same
lines on any run; a change that moves a single bit of any sensor or trial shows here.
Issue #17's speed-ups were each checked this way (docs/status.md, Fast lab, session 13).

    python bench/fingerprint.py > before.txt   # on the old tree
    python bench/fingerprint.py > after.txt    # on the new one
    diff before.txt after.txt                  # empty: bit-identical
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from grasp_nodes.core.hand_port import ArmCmd, ControlCmd, HandCmd
from grasp_nodes.experiments.trial import run_trial
from sim_bridge.world import SimConfig, SimWorld

# (skill, object, run_trial keywords): every hand family and the shaken path
TRIALS = (
    ("surface_grasp", "allen_wrench", {"seed": 2}),
    ("contact_relative_close", "tape_roll", {"seed": 2}),
    ("fingerwalk", "cylinder:r=0.012,h=0.15,mass=0.1", {"seed": 2}),
    ("feed_forward_grasp", "pvc_tube", {"hand": "sdm", "seed": 1, "shake": False}),
    ("feed_forward_grasp", "pvc_tube", {"hand": "sdm", "seed": 3, "shake": True}),
)
# (hand, object, mount, arm start, hand params, arm target): every simulated hand
SCENES = (
    ("ihy", "pvc_tube", "fixed", (0.0, -0.12, 0.075, 0.0), {"mounting": "side"},
     (0.0, -0.06, 0.075, 0.0)),
    ("ihy", "pvc_tube", "free", None, None, None),
    ("ihy_stiff", "wood_block", "fixed", None, None, None),
    ("sdm", "pvc_tube", "fixed", None, None, None),
    ("sdm_stiff", "pvc_tube", "free", None, None, None),
    ("test_finger", "wood_block", "fixed", None, None, None),
    ("test_finger_stiff", "pvc_tube", "fixed", None, None, None),
)
TICKS = 250
WALL_CLOCK_KEYS = ("wall_time_s", "timing")


def feed(h, x) -> None:
    """Hash a value by type and bytes: arrays with dtype and shape, dataclasses field by field."""
    if x is None:
        h.update(b"N")
    elif isinstance(x, np.ndarray):
        h.update(str((x.dtype, x.shape)).encode())
        h.update(np.ascontiguousarray(x).tobytes())
    elif isinstance(x, list | tuple):
        h.update(b"[")
        for v in x:
            feed(h, v)
        h.update(b"]")
    elif hasattr(x, "__dataclass_fields__"):
        h.update(type(x).__name__.encode())
        for k in x.__dataclass_fields__:
            feed(h, getattr(x, k))
    else:
        h.update(repr(x).encode())


def trial_digest(skill: str, obj: str, kw: dict) -> tuple[str, str]:
    try:
        record = run_trial(skill, obj, **kw)
    except Exception as exc:  # an error is part of the fingerprint too
        record = {"error": repr(exc)}
    for key in WALL_CLOCK_KEYS:
        record.pop(key, None)
    text = json.dumps(record, sort_keys=True, default=str)
    return str(record.get("outcome", record.get("error"))), hashlib.sha256(
        text.encode()).hexdigest()


def scene_digest(world, hand, obj, mount, start, hand_params, target) -> str:
    world.load_scene(hand, obj, mount, seed=1, arm_start=start, hand_params=hand_params)
    info = world.hand.info()
    close = {a: (0.02 if info.actuator_mode == "position" else 25.0) for a in info.actuators}
    mode = info.actuator_mode if info.actuator_mode in ("position", "tension") else "hold"
    p0 = world.arm.measured_pose()
    goal = np.array(target) if target is not None else p0 + np.array([0.0, 0.04, -0.03, 0.05])
    h = hashlib.sha256()
    for k in range(TICKS):
        hand_cmd = HandCmd(mode, close) if (k > 80 and mode != "hold") else HandCmd("hold")
        if k == 200:
            arm = ArmCmd("position", p0 + np.array([0.0, 0.0, 0.05, 0.0]), 0.05)
        elif k < 200:
            arm = ArmCmd("position", goal, 0.05)
        else:
            arm = None
        feed(h, world.step_control_tick(ControlCmd(k, arm, hand_cmd) if arm is not None
                                        else None))
    gt = world.ground_truth
    feed(h, [gt.object_pose(), gt.hand_object_forces(), gt.hand_object_wrench_force(),
             gt.mount_wrench(), sorted(gt.hand_joint_angles().items())])
    return h.hexdigest()


def main() -> int:
    total = hashlib.sha256()
    for skill, obj, kw in TRIALS:
        outcome, digest = trial_digest(skill, obj, kw)
        print(f"trial {skill:24s} {obj:34s} {json.dumps(kw, sort_keys=True):44s} "
              f"{outcome:18s} {digest[:16]}", flush=True)
        total.update(bytes.fromhex(digest))
    world = SimWorld(SimConfig.from_yaml())
    for scene in SCENES:
        digest = scene_digest(world, *scene)
        print(f"scene {scene[0]:18s} {scene[1]:10s} {scene[2]:5s} {digest[:16]}", flush=True)
        total.update(bytes.fromhex(digest))
    print(f"ALL {total.hexdigest()[:16]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
