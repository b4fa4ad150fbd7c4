"""Benchmark: sweep throughput, 2 workers vs 1 (target ratio >= 1.8 on 2 cores, issue #17),
long-lived workers vs a fresh process per trial, and the Dask executor vs the local pool.

run() -> {"name": {"value", "unit", "baseline", "ratio", "note"}}. Every figure is measured
against a baseline in the same run. The trial is the real runner
(grasp_nodes.experiments.trial.run_trial: pybullet scene, SDM hand, feed-forward grasp of the
PVC tube, §2.4) if it imports, else a CPU-bound stand-in (`cpu_trial` below); the note says
which. The sweep is N_TRIALS seeds of the nominal offset: trials of equal work, so the 2-vs-1
ratio measures the executor's scaling, not how unevenly the grid's trials split over two
workers. Each wall time is the whole run_sweep call, worker start-up (imports) included;
the 2-vs-1 ratio is the median of PAIRS interleaved (1-worker, 2-worker) pairs. The
local executor keeps one long-lived worker per core (sim_bridge.world_pool); the "fresh"
baseline starts a process per trial (``reuse=False``, the executor before issue #17). The Dask
time includes starting its LocalCluster. The machine's load while this ran is in each entry's
``load_average`` (bench/run.py): other work on a 2-core machine lowers the 2-vs-1 ratio.
"""

from __future__ import annotations

import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

BENCH_DIR = Path(__file__).resolve().parent
sys.path[:0] = [str(BENCH_DIR), str(BENCH_DIR.parent)]  # spawned workers import bench_sweep

from grasp_nodes.experiments.grid import parse_grid  # noqa: E402
from grasp_nodes.experiments.sweep import SweepSpec, run_sweep  # noqa: E402

N_TRIALS = int(os.environ.get("GRASP_BENCH_SWEEP_TRIALS", "12"))
# interleaved (1-worker, 2-worker) sweep pairs; the ratio of record is the median pair's
# (session 16: single pairs gave 1.53-2.09 in runs minutes apart; docs/parameters.md)
PAIRS = int(os.environ.get("GRASP_BENCH_SWEEP_PAIRS", "3"))


def cpu_trial(skill, object_spec, hand=None, offset=(0.0, 0.0, 0.0), seed=0, params=None):
    """CPU-bound stand-in with run_trial's signature (~2 s of arithmetic)."""
    acc = 0.0
    for k in range(6_000_000):
        acc += math.sin(k * 1e-3 + seed)
    return {"skill": skill, "object": object_spec, "hand": hand, "offset": list(offset),
            "seed": seed, "success": abs(offset[0]) < 0.03, "outcome": "success",
            "reason": "stand-in", "max_planar_force_n": abs(acc) % 5, "duration_s": 0.0}


def _trial_fn() -> tuple[str | None, str]:
    try:
        import grasp_nodes.experiments.trial  # noqa: F401

        return None, "real run_trial (feed_forward_grasp, sdm, pvc_tube)"
    except Exception:  # missing, or mid-edit: measure the executors with the stand-in
        return "bench_sweep:cpu_trial", "CPU-bound stand-in trial (run_trial not available)"


def _time(spec: SweepSpec, workers: int, executor: str, trial_fn, reuse: bool = True) -> float:
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        t0 = time.perf_counter()
        run_sweep(spec, Path(tmp) / "s", workers=workers, executor=executor, trial_fn=trial_fn,
                  progress=False, plot=False, reuse=reuse)
        return time.perf_counter() - t0


def _load() -> str:
    try:
        return "load average " + " ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return "load average n/a"


def run() -> dict:
    trial_fn, what = _trial_fn()
    spec = SweepSpec("feed_forward_grasp", "pvc_tube", parse_grid("0"), "sdm", seeds=N_TRIALS)
    load_before = _load()
    pairs = [(_time(spec, 1, "local", trial_fn), _time(spec, 2, "local", trial_fn))
             for _ in range(PAIRS)]  # interleaved: each ratio from sweeps seconds apart
    ratios = [a / b for a, b in pairs]
    t1, t2 = pairs[ratios.index(statistics.median_low(ratios))]  # the median pair
    load_after = _load()
    tfresh = _time(spec, 2, "local", trial_fn, reuse=False)
    td = _time(spec, 2, "dask", trial_fn)
    per_min = lambda t: N_TRIALS / t * 60.0  # noqa: E731
    return {
        "sweep_trials_per_min_2_workers": {
            "value": per_min(t2), "unit": "trials/min", "baseline": per_min(t1),
            "ratio": t1 / t2,
            "note": f"{N_TRIALS} equal trials (seeds of one offset), local pool of long-lived "
                    f"workers, 2 vs 1 (baseline), start-up included; {what}; the median of "
                    f"{PAIRS} interleaved (1, 2)-worker pairs (ratios "
                    f"{', '.join(f'{r:.2f}' for r in ratios)}); target ratio >= 1.8 on 2 "
                    f"cores; {load_before} before, {load_after} after (other load lowers it)"},
        "sweep_reused_vs_fresh_2_workers": {
            "value": per_min(t2), "unit": "trials/min", "baseline": per_min(tfresh),
            "ratio": tfresh / t2,
            "note": f"same sweep, 2 workers: long-lived workers reusing their pybullet worlds vs "
                    f"a fresh spawned process per trial (baseline: imports per trial); {what}"},
        "sweep_dask_vs_local_wall": {
            "value": td, "unit": "s", "baseline": t2, "ratio": td / t2,
            "note": f"same {N_TRIALS}-trial sweep, 2 workers: Dask LocalCluster (incl. its "
                    f"start-up, a fresh world per trial) vs the local pool (baseline); ratio > 1 "
                    f"= Dask slower; {what}"},
    }


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=1))
