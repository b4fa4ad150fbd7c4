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


def _fresh_process() -> tuple[float, float]:
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", FRESH], cwd=ROOT, capture_output=True,
                         text=True, check=True, timeout=600)
    return time.perf_counter() - t0, float(out.stdout.strip().splitlines()[-1])


def _warm_worker() -> tuple[float, float]:
    from grasp_nodes.experiments.trial import run_trial
    from sim_bridge import world_pool

    was_on = world_pool.reuse_enabled()
    world_pool.enable_reuse()
    try:
        run_trial(*TRIAL, **KW)  # warm-up: imports done, world connected
        t0 = time.perf_counter()
        sim = run_trial(*TRIAL, **KW)["duration_s"]
        return time.perf_counter() - t0, float(sim)
    finally:
        if not was_on:
            world_pool.close_all()


def run() -> dict:
    fresh_wall, fresh_sim = _fresh_process()
    warm_wall, warm_sim = _warm_worker()
    if abs(fresh_sim - warm_sim) > 1e-9:
        raise RuntimeError(f"the trial differs: {fresh_sim} s fresh vs {warm_sim} s warm")
    per_fresh, per_warm = fresh_wall / fresh_sim, warm_wall / warm_sim
    return {
        "trial_wall_per_sim_second": {
            "value": per_warm, "unit": "s wall / s sim", "baseline": per_fresh,
            "ratio": per_fresh / per_warm,
            "note": f"{TRIAL[0]} sdm {TRIAL[1]}, {warm_sim:.2f} s simulated: warm long-lived "
                    "worker (world reuse) vs a fresh process (imports + trial, baseline); "
                    "target ratio >= 2"},
    }


if __name__ == "__main__":
    print(json.dumps(run(), indent=1))
