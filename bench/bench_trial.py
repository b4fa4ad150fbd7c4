"""Benchmark: wall time per simulated second of one in-process trial, in a warm long-lived
worker vs in a fresh process (issue #17: "trial wall time per simulated second halved").

run() -> {"name": {"value", "unit", "baseline", "ratio", "note"}}. Both are measured in this
run on the same trial (SDM feed-forward grasp of the PVC tube, §2.4, no shake, so the simulated
time is the skill's duration). Baseline: a fresh Python process that imports the simulator and
runs the trial (what the sweep executor paid per trial before issue #17), wall time of the
whole process. Measured: the same trial in this process with world reuse on
(sim_bridge.world_pool), after one warm-up trial: what a long-lived sweep worker pays.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

TRIAL = ("feed_forward_grasp", "pvc_tube")
KW = {"hand": "sdm", "offset": (0.0, 0.0, 0.0), "seed": 1, "shake": False}
FRESH = ("import json, sys\nfrom grasp_nodes.experiments.trial import run_trial\n"
         f"r = run_trial(*{TRIAL!r}, **{KW!r})\nprint(json.dumps(r['duration_s']))\n")


def _fresh_process() -> tuple[float, float, float]:
    """(wall s, CPU s, simulated s) of a fresh process running the trial."""
    import resource

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", FRESH], cwd=ROOT, capture_output=True,
                         text=True, check=True, timeout=600)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, float(out.stdout.strip().splitlines()[-1])


def _warm_worker() -> tuple[float, float, float]:
    """(wall s, CPU s, simulated s) of the trial in a warm worker (world reuse on)."""
    from grasp_nodes.experiments.trial import run_trial
    from sim_bridge import world_pool

    was_on = world_pool.reuse_enabled()
    world_pool.enable_reuse()
    try:
        run_trial(*TRIAL, **KW)  # warm-up: imports done, world connected
        t0, c0 = time.perf_counter(), time.process_time()
        sim = run_trial(*TRIAL, **KW)["duration_s"]
        return time.perf_counter() - t0, time.process_time() - c0, float(sim)
    finally:
        if not was_on:
            world_pool.close_all()


def run() -> dict:
    fresh = _fresh_process()
    warm = _warm_worker()
    if abs(fresh[2] - warm[2]) > 1e-9:
        raise RuntimeError(f"the trial differs: {fresh[2]} s fresh vs {warm[2]} s warm")
    sim = warm[2]
    out = {}
    # wall time (the figure of record) and CPU time (without the waiting for a core that other
    # work on a shared machine adds)
    for k, suffix, clock in ((0, "", "wall"), (1, "_cpu", "CPU")):
        per_fresh, per_warm = fresh[k] / sim, warm[k] / sim
        out[f"trial_wall_per_sim_second{suffix}"] = {
            "value": per_warm, "unit": f"s {clock} / s sim", "baseline": per_fresh,
            "ratio": per_fresh / per_warm,
            "note": f"{TRIAL[0]} sdm {TRIAL[1]}, {sim:.2f} s simulated, {clock} time: warm "
                    "long-lived worker (world reuse) vs a fresh process (imports + trial, "
                    "baseline); target ratio >= 2"}
    return out


if __name__ == "__main__":
    print(json.dumps(run(), indent=1))
