"""Deterministic stand-in trials for the generality benchmark tests (importable by workers).

`fake_trial` has run_trial's signature. It succeeds when the offset is small enough for the
skill (sensing skills tolerate more, as the thesis says) and the object light enough, so the
summary numbers and the comparisons are known without simulating.
"""

from __future__ import annotations

import math
import re

TOLERANCE_M = {"reactive_align_grasp": 0.12, "contact_relative_close": 0.035}
DEFAULT_TOLERANCE_M = 0.02
MAX_MASS_KG = 0.3


def spec_mass(object_spec: str) -> float:
    return float(re.search(r"mass=([0-9.eE+-]+)", object_spec).group(1))


def fake_trial(skill, object_spec, hand=None, offset=(0.0, 0.0, 0.0), seed=0, params=None,
               mount=None):
    dx, dy, dyaw = (float(v) for v in offset)
    mass = spec_mass(object_spec)
    off = math.hypot(dx, dy) > TOLERANCE_M.get(skill, DEFAULT_TOLERANCE_M)
    heavy = mass > MAX_MASS_KG
    ok = not off and not heavy
    outcome = "success" if ok else ("slipped" if heavy else "pushed_away")
    return {"skill": skill, "object": object_spec, "hand": hand, "offset": [dx, dy, dyaw],
            "seed": int(seed), "success": ok, "outcome": outcome,
            "reason": "" if ok else f"fake: mass {mass} kg, offset {math.hypot(dx, dy):.3f} m",
            "max_planar_force_n": None, "duration_s": 1.0}
