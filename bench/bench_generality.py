"""Benchmark: `grasp generality` — every skill over objects sampled from its object class
(issue #18; config/object_classes.yaml), at the nominal pose and at offsets inside its basin.

run() -> {"name": {"value", "unit", "baseline", "ratio", "note"}}. Success rates are not
timing figures: "value" is a skill's success rate; for the thesis' comparisons (reactive vs
feed-forward, contact-relative vs open-loop, same objects and offsets) the baseline is the
second skill's rate on the same trials and "ratio" their quotient. Environment:
GRASP_BENCH_GENERALITY_N (objects per skill, default 30: the issue's "at least 30"),
GRASP_BENCH_GENERALITY_WORKERS (default 2), GRASP_BENCH_GENERALITY_OUT (a directory to keep
and resume; default a fresh temporary one). The full run is hundreds of simulated trials.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

BENCH_DIR = Path(__file__).resolve().parent
sys.path[:0] = [str(BENCH_DIR.parent)]

from grasp_nodes.experiments.generality import (  # noqa: E402
    GeneralitySpec,
    default_skills,
    run_generality,
)


def _rate_entry(skill: str, cond: str, s: dict) -> dict:
    r = s[cond]
    ci = r["wilson95"]
    where = "at the nominal pose" if cond == "nominal" else "at an offset inside its basin"
    fails = ", ".join(f"{k} {v}" for k, v in s["all"]["failures"].items()) or "none"
    return {"value": r["rate"], "unit": "success fraction", "baseline": None, "ratio": None,
            "note": f"{skill} on {r['n']} objects of class {s['class']} {where}; 95 % Wilson "
                    f"{'n/a' if ci is None else f'{ci[0]:.2f}-{ci[1]:.2f}'}; failures (both "
                    f"conditions): {fails}"}


def _comparison_entry(c: dict) -> dict:
    o = c["offset"]
    ratio = o["rate_a"] / o["rate_b"] if o["rate_b"] else None
    return {"value": o["rate_a"], "unit": "success fraction", "baseline": o["rate_b"],
            "ratio": ratio,
            "note": f"{c['a']} vs {c['b']} (baseline) on the same {o['n']} objects and offsets; "
                    f"only {c['a']}: {o['only_a']}, only {c['b']}: {o['only_b']}, exact "
                    f"McNemar p {o['mcnemar_p']:.2g}; thesis: {c['thesis'] or 'no claim'}"}


def run() -> dict:
    n = int(os.environ.get("GRASP_BENCH_GENERALITY_N", "30"))
    workers = int(os.environ.get("GRASP_BENCH_GENERALITY_WORKERS", "2"))
    keep = os.environ.get("GRASP_BENCH_GENERALITY_OUT")
    spec = GeneralitySpec(default_skills(), n, seed=0)
    with tempfile.TemporaryDirectory(prefix="bench_generality_") as tmp:
        out = Path(keep) if keep else Path(tmp) / "generality"
        summary = run_generality(spec, out, workers=workers, progress=False).results["summary"]
    entries = {}
    for skill, s in summary["skills"].items():
        for cond in ("nominal", "offset"):
            entries[f"generality_{skill}_{cond}"] = _rate_entry(skill, cond, s)
    for c in summary["comparisons"]:
        entries[f"generality_{c['a']}_vs_{c['b']}_offset"] = _comparison_entry(c)
    return entries


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=1))
