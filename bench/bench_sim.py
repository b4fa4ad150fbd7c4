"""Benchmark: in-process real-time factor of a full sensor scene vs bare pybullet stepping.

run() -> {"name": {"value", "unit", "baseline", "ratio", "note"}}. Both numbers are measured in
the same run on the same scene (i-HY hand grasping the PVC tube on the F/T mount; SDM if the
i-HY hand is not available). Baseline: the time pybullet's ``stepSimulation`` alone takes for
the same trajectory (replayed: same seed, same commands, so the same contacts and solver load;
no arm PID, hand actuation, contact query or sensors counted). Measured: SimWorld with arm
control, hand actuation and every sensor (piezo / taxels / encoders / servos / flexure / F/T).
(Stepping the scene with nothing driving it is not the same scene: the arm falls and the grasp
opens; holding it with pybullet's built-in motors adds solver rows and is slower than ours.)
Target (issue #17): ratio >= 0.8. The four timed runs are repeated REPEATS times,
interleaved, and each ratio is the median of the repetitions'. Each figure twice: wall time,
and the thread's CPU time (robust against other processes on a shared machine). The
``*_cpu_same_run`` entries take the
baseline from the run they divide (the stepping time inside it): two runs seconds apart on a
loaded 2-core machine differ in CPU time per step by up to 40 %, more than the effect measured.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np

from grasp_nodes.core.errors import SpecError
from grasp_nodes.core.hand_port import ArmCmd, ControlCmd, HandCmd
from sim_bridge.world import SimConfig, SimWorld

SIM_SECONDS = 3.0
# interleaved repetitions of the four timed runs; each ratio of record is the median of the
# repetitions' ratios (session 16: one repetition's wall ratio moved 0.67-0.87 between runs
# minutes apart while the same-run CPU ratio stayed 0.80-0.83; docs/parameters.md)
REPEATS = int(os.environ.get("GRASP_BENCH_SIM_REPEATS", "5"))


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


def _repetition(world: SimWorld, n_ticks: int) -> dict[str, np.ndarray]:
    """One interleaved repetition: the sensor scene twice (plain, then with its stepping timed)
    and the control-only scene twice, each [wall s, CPU s]."""
    out = {}
    world.config.sensors = True
    _load(world)
    out["full"] = _time_full(world, n_ticks)
    _load(world)  # same seed, same commands: the identical trajectory again
    out["full_timed"], out["bare"] = _time_with_stepping(world, n_ticks)
    world.config.sensors = False
    _load(world)
    out["control"] = _time_full(world, n_ticks)
    _load(world)
    out["control_timed"], out["control_bare"] = _time_with_stepping(world, n_ticks)
    return out


def _median_row(values: list[float], baselines: list[float], ratios: list[float], unit: str,
                note: str) -> dict:
    return {"value": float(np.median(values)), "unit": unit,
            "baseline": float(np.median(baselines)), "ratio": float(np.median(ratios)),
            "note": f"{note}; median of {len(ratios)} interleaved repetitions (ratios "
                    f"{min(ratios):.3f}-{max(ratios):.3f})"}


def run() -> dict:
    cfg = SimConfig.from_yaml()
    n_ticks = round(SIM_SECONDS / cfg.control_period)
    n_steps = n_ticks * round(cfg.control_period / cfg.physics_dt)
    world = SimWorld(cfg)
    try:
        hand = _load(world)
        reps = [_repetition(world, n_ticks) for _ in range(REPEATS)]
    finally:
        world.close()
    sim_time = n_steps * cfg.physics_dt
    scene = f"{hand} scene, {sim_time:.1f} s sim at {1 / cfg.physics_dt:.0f} Hz"
    out = {}
    # wall time (the figure of record) and this thread's CPU time (the same ratio without the
    # waiting for a core that other work on a shared machine adds to wall time); each ratio
    # from one repetition's runs, seconds apart (the VM's speed moves between repetitions)
    for k, suffix, clock in ((0, "", "wall"), (1, "_cpu", "CPU")):
        bare = [sim_time / r["bare"][k] for r in reps]
        for name, key, what in (("all_sensors", "full", "every sensor"),
                                ("control_only", "control",
                                 "arm PID + hand actuation + contact query, sensors off")):
            rtf = [sim_time / r[key][k] for r in reps]
            out[f"sim_realtime_factor_{name}{suffix}"] = _median_row(
                rtf, bare, [a / b for a, b in zip(rtf, bare, strict=True)], "x real time",
                f"{scene}, {what}; {clock} time; baseline = stepSimulation time alone on the "
                "same trajectory" + ("; target ratio >= 0.8 (issue #17)"
                                     if name == "all_sensors" else ""))
    # the same ratios with the baseline measured inside the same run (see _time_with_stepping)
    for name, total, stepping, what in (("all_sensors", "full_timed", "bare", "every sensor"),
                                        ("control_only", "control_timed", "control_bare",
                                         "sensors off")):
        out[f"sim_realtime_factor_{name}_cpu_same_run"] = _median_row(
            [sim_time / r[total][1] for r in reps], [sim_time / r[stepping][1] for r in reps],
            [r[stepping][1] / r[total][1] for r in reps], "x real time",
            f"{scene}, {what}; CPU time; baseline = the stepSimulation time inside the same run "
            "(same load; its timer calls count against the scene)")
    return out


if __name__ == "__main__":
    for name, row in run().items():
        print(f"{name}: {row['value']:.2f} {row['unit']} (baseline {row['baseline']:.2f}, "
              f"ratio {row['ratio']:.2f}) - {row['note']}")
