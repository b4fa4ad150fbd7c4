"""Benchmark: wall time per simulated second of one in-process trial, in a warm long-lived
worker vs in a fresh process, and against the issue-day tree (issue #17: "trial wall time per
simulated second halved against today's in-process trial").

run() -> {"name": {"value", "unit", "baseline", "ratio", "note"}}. Both are measured in this
run on the same trial (SDM feed-forward grasp of the PVC tube, §2.4, no shake, so the simulated
time is the skill's duration). Baseline: a fresh Python process that imports the simulator and
runs the trial (what the sweep executor paid per trial before issue #17), wall time of the
whole process. Measured: the same trial in this process with world reuse on
(sim_bridge.world_pool), after one warm-up trial: what a long-lived sweep worker pays.

`trial_wall_per_sim_second_vs_issue_day`: the same warm second trial in a fresh interpreter
of this tree and of the tree the issue was filed against (ISSUE_DAY, checked out from git
into a temporary worktree and removed after), interleaved REPS times in this run, medians.
Skipped with a note where the history is not there (a shallow clone).
"""

from __future__ import annotations

import json
import os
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


ISSUE_DAY = "ddde70a^"  # the tree before the first issue-17 change (docs/status.md, Fast lab)
REPS = 3
WARM = ("import json, sys, time\nfrom grasp_nodes.experiments.trial import run_trial\n"
        "try:\n    from sim_bridge import world_pool\n    world_pool.enable_reuse()\n"
        "except ImportError:\n    pass  # the issue-day tree: no world pool\n"
        f"run_trial(*{TRIAL!r}, **{KW!r})\n"
        "t0, c0 = time.perf_counter(), time.process_time()\n"
        f"r = run_trial(*{TRIAL!r}, **{KW!r})\n"
        "print(json.dumps([time.perf_counter() - t0, time.process_time() - c0, "
        "r['duration_s']]))\n")


def _warm_in(tree: Path) -> tuple[float, float, float]:
    """(wall s, CPU s, simulated s) of the warm second trial in a fresh interpreter of `tree`."""
    out = subprocess.run([sys.executable, "-c", WARM], cwd=tree, capture_output=True, text=True,
                         check=True, timeout=600, env={**os.environ, "PYTHONPATH": str(tree)})
    return tuple(json.loads(out.stdout.strip().splitlines()[-1]))


def vs_issue_day() -> dict:
    """This tree's warm trial against ISSUE_DAY's, interleaved in this run (module doc)."""
    import statistics
    import tempfile

    with tempfile.TemporaryDirectory(prefix="bench_issue_day_") as tmp:
        old = Path(tmp) / "tree"
        made = subprocess.run(["git", "worktree", "add", "-f", "--detach", str(old), ISSUE_DAY],
                              cwd=ROOT, capture_output=True, text=True)
        if made.returncode != 0:
            return {"trial_wall_per_sim_second_vs_issue_day": {
                "skipped": f"no {ISSUE_DAY} in this clone: {made.stderr.strip()[:200]}"}}
        try:
            runs = {"new": [], "old": []}
            for _ in range(REPS):
                runs["new"].append(_warm_in(ROOT))
                runs["old"].append(_warm_in(old))
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(old)], cwd=ROOT,
                           capture_output=True)
    if {r[2] for r in runs["new"]} != {r[2] for r in runs["old"]}:
        raise RuntimeError(f"the trial differs from the issue day's: {runs}")
    sim = runs["new"][0][2]
    out = {}
    for k, suffix, clock in ((0, "", "wall"), (1, "_cpu", "CPU")):
        new = statistics.median(r[k] for r in runs["new"]) / sim
        base = statistics.median(r[k] for r in runs["old"]) / sim
        out[f"trial_wall_per_sim_second_vs_issue_day{suffix}"] = {
            "value": new, "unit": f"s {clock} / s sim", "baseline": base, "ratio": base / new,
            "note": f"{TRIAL[0]} sdm {TRIAL[1]}, {sim:.2f} s simulated, the warm second trial "
                    f"of a fresh interpreter, {clock} time, median of {REPS} interleaved: this "
                    f"tree vs {ISSUE_DAY} (the issue day); target ratio >= 2 (issue #17)"}
    return out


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
                    "baseline)"}
    out.update(vs_issue_day())
    return out


if __name__ == "__main__":
    print(json.dumps(run(), indent=1))
