"""Deterministic stand-in trial functions for sweep tests (importable by worker processes).

`fake_trial` has run_trial's signature. Its synthetic basin is the thesis' ch. 2 cylinder
feed-forward region (§2.6: +-80 mm in x, -30...+50 mm in y) so summary numbers are known.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

BASIN_X_M = 0.080
BASIN_Y_M = (-0.030, 0.050)
BASIN_YAW_RAD = math.radians(30.0)


def inside_basin(dx: float, dy: float, dyaw: float = 0.0) -> bool:
    eps = 1e-9
    return (abs(dx) <= BASIN_X_M + eps and BASIN_Y_M[0] - eps <= dy <= BASIN_Y_M[1] + eps
            and abs(dyaw) <= BASIN_YAW_RAD + eps)


def fake_trial(skill, object_spec, hand=None, offset=(0.0, 0.0, 0.0), seed=0, params=None,
               mount=None):
    """Success inside the synthetic basin; force grows with the offset; seed adds a jitter."""
    p = dict(params or {})
    dx, dy, dyaw = (float(v) for v in offset)
    if p.get("calls_log"):
        with open(p["calls_log"], "a") as fh:  # one short O_APPEND write per call
            fh.write(f"{dx:.6f},{dy:.6f},{dyaw:.6f},{seed}\n")
    if p.get("fail_marker") and Path(p["fail_marker"]).exists() and dx > p["fail_above_dx"]:
        raise RuntimeError(f"injected failure at dx={dx}")
    if p.get("sleep_s"):
        time.sleep(float(p["sleep_s"]))
    ok = inside_basin(dx, dy, dyaw)
    force = 3.0 + 25.0 * math.hypot(dx, dy) + (seed % 97) * 1e-3
    return {"skill": skill, "object": object_spec, "hand": hand or "sdm",
            "offset": [dx, dy, dyaw], "seed": int(seed), "success": ok,
            "outcome": "success" if ok else "dropped", "reason": "" if ok else "outside basin",
            "max_planar_force_n": force, "duration_s": 1.0 + dx,
            # the close's share of it (run_trial: before the lift), so reports can use either
            "max_planar_force_before_lift_n": force - 0.5,
            "mount": mount or "default"}

