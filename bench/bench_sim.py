"""Benchmark: in-process real-time factor of a full sensor scene vs bare pybullet stepping.

run() -> {"name": {"value", "unit", "baseline", "ratio", "note"}}. Both numbers are measured in
the same run on the same scene (i-HY hand grasping the PVC tube on the F/T mount; SDM if the
i-HY hand is not available). Baseline: the time pybullet's ``stepSimulation`` alone takes for
the same trajectory (replayed: same seed, same commands, so the same contacts and solver load;
no arm PID, hand actuation, contact query or sensors counted). Measured: SimWorld with arm
control, hand actuation and every sensor (piezo / taxels / encoders / servos / flexure / F/T).
(Stepping the scene with nothing driving it is not the same scene: the arm falls and the grasp
opens; holding it with pybullet's built-in motors adds solver rows and is slower than ours.)
Target (issue #17): ratio >= 0.8. Each figure twice: wall time, and the thread's CPU time
(robust against other processes on a shared machine). The ``*_cpu_same_run`` entries take the
baseline from the run they divide (the stepping time inside it): two runs seconds apart on a
loaded 2-core machine differ in CPU time per step by up to 40 %, more than the effect measured.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np

from grasp_nodes.core.errors import SpecError
from grasp_nodes.core.hand_port import ArmCmd, ControlCmd, HandCmd
from sim_bridge.world import SimConfig, SimWorld

SIM_SECONDS = 3.0


def _load(world: SimWorld) -> str:
    for hand in ("ihy", "sdm"):
        try:
            # side mounting: the bench approaches the tube horizontally (palm normal +y)
            world.load_scene(hand, "pvc_tube", "fixed", seed=0,
                             arm_start=(0.0, -0.12, 0.075, 0.0),
                             hand_params={"mounting": "side"} if hand == "ihy" else None)
            return hand
        except SpecError:
            continue
    raise SpecError("no hand available for the benchmark")


def _commands(world: SimWorld, n_ticks: int) -> list[ControlCmd]:
    """Approach, close, hold: contacts and every sensor active for most of the run."""
    info = world.hand.info()
    close = {a: (0.01 if info.actuator_mode == "position" else 30.0) for a in info.actuators}
    mode = "position" if info.actuator_mode == "position" else "tension"
    target = np.array([0.0, -0.06, 0.075, 0.0])
    cmds = []
    for k in range(n_ticks):
        hand = HandCmd(mode, close) if k > n_ticks // 3 else HandCmd("hold")
        cmds.append(ControlCmd(k, ArmCmd("position", target, 0.05), hand))
    return cmds


def _time_full(world: SimWorld, n_ticks: int) -> np.ndarray:
    """[wall s, CPU s] of the scene's ticks."""
    cmds = _commands(world, n_ticks)
    t0, c0 = time.perf_counter(), time.thread_time()
    for cmd in cmds:
        world.step_control_tick(cmd)
    return np.array([time.perf_counter() - t0, time.thread_time() - c0])


def _time_with_stepping(world: SimWorld, n_ticks: int) -> tuple[np.ndarray, np.ndarray]:
    """Run the same (deterministic) trajectory, timing the whole run AND, inside it, only the
    stepSimulation calls: ([wall s, CPU s] of the run, [wall s, CPU s] of the stepping).

    The stepping time is the baseline of both ratios. Its run total gives the same-run ratio
    (stepping / total of ONE run: both under the same machine load, which on a shared machine
    moves between two runs by more than the effect measured; the timer calls count against
    the scene, so that ratio errs low)."""
    import pybullet as p  # after sim_bridge.world: imported with its banner silenced

    original = p.stepSimulation
    spent = np.zeros(2)

    def timed(*args, **kwargs):
        t0, c0 = time.perf_counter(), time.thread_time()
        original(*args, **kwargs)
        spent[0] += time.perf_counter() - t0
        spent[1] += time.thread_time() - c0

    p.stepSimulation = timed
    try:
        total = _time_full(world, n_ticks)
    finally:
        p.stepSimulation = original
    return total, spent


def run() -> dict:
    cfg = SimConfig.from_yaml()
    n_ticks = round(SIM_SECONDS / cfg.control_period)
    n_steps = n_ticks * round(cfg.control_period / cfg.physics_dt)
    world = SimWorld(cfg)
    try:
        hand = _load(world)
        full = _time_full(world, n_ticks)
        _load(world)  # same seed, same commands: the identical trajectory again
        full_timed, bare = _time_with_stepping(world, n_ticks)
        world.config.sensors = False
        _load(world)
        control_only = _time_full(world, n_ticks)
        _load(world)
        control_timed, control_bare = _time_with_stepping(world, n_ticks)
    finally:
        world.close()
    sim_time = n_steps * cfg.physics_dt
    rtf_full, rtf_bare, rtf_ctrl = sim_time / full, sim_time / bare, sim_time / control_only
    scene = f"{hand} scene, {sim_time:.1f} s sim at {1 / cfg.physics_dt:.0f} Hz"
    out = {}
    # wall time (the figure of record) and this thread's CPU time (the same ratio without the
    # waiting for a core that other work on a shared machine adds to wall time)
    for k, suffix, clock in ((0, "", "wall"), (1, "_cpu", "CPU")):
        out[f"sim_realtime_factor_all_sensors{suffix}"] = {
            "value": rtf_full[k], "unit": "x real time", "baseline": rtf_bare[k],
            "ratio": rtf_full[k] / rtf_bare[k],
            "note": f"{scene}; {clock} time; baseline = stepSimulation time alone on the same "
                    "trajectory; target ratio >= 0.8 (issue #17)",
        }
        out[f"sim_realtime_factor_control_only{suffix}"] = {
            "value": rtf_ctrl[k], "unit": "x real time", "baseline": rtf_bare[k],
            "ratio": rtf_ctrl[k] / rtf_bare[k],
            "note": f"arm PID + hand actuation + contact query, sensors off; {clock} time",
        }
    # the same ratios with the baseline measured inside the same run (see _time_with_stepping)
    for name, total, stepping, what in (
            ("all_sensors", full_timed, bare, "every sensor"),
            ("control_only", control_timed, control_bare, "sensors off")):
        out[f"sim_realtime_factor_{name}_cpu_same_run"] = {
            "value": sim_time / total[1], "unit": "x real time",
            "baseline": sim_time / stepping[1], "ratio": stepping[1] / total[1],
            "note": f"{scene}, {what}; CPU time; baseline = the stepSimulation time inside the "
                    "same run (same load; its timer calls count against the scene)",
        }
    return out


if __name__ == "__main__":
    for name, row in run().items():
        print(f"{name}: {row['value']:.2f} {row['unit']} (baseline {row['baseline']:.2f}, "
              f"ratio {row['ratio']:.2f}) - {row['note']}")
