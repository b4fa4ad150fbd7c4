"""A short soak of the default graph (grasp_nodes/experiments/soak.py, `grasp soak`).

Lockstep and real-time pacing, SOAK_MINUTES each (env GRASP_SOAK_MINUTES, default 3): rounds of
scene load/reset + an empty perception skill + the judge's shake. Figures against baselines
of the same run: rounds answered / rounds made, rounds held / rounds made, node RSS growth
against the issue's 10 % budget (#16), messages the recorder got against the messages the
simulator announced in real-time pacing, and the wall time of a soak round against one
in-process trial of the same skill (what the graph costs over pybullet in this process).
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

MINUTES = float(os.environ.get("GRASP_SOAK_MINUTES", "3"))
RSS_BUDGET = 0.10  # issue #16: node RSS may grow less than 10 % over a soak


def _in_process_round_s() -> float:
    from grasp_nodes.experiments.trial import run_trial

    t0 = time.monotonic()
    run_trial("surface_grasp", "allen_wrench")
    return time.monotonic() - t0


def run() -> dict[str, dict]:
    from grasp_nodes.experiments.soak import run_soak

    out: dict[str, dict] = {}
    with tempfile.TemporaryDirectory(prefix="bench_soak_") as tmp:
        for pacing in ("lockstep", "realtime"):
            s = run_soak(MINUTES, Path(tmp) / pacing, realtime=pacing == "realtime")
            n = s["rounds"]
            note = f"{MINUTES:g} min {pacing}, {n} rounds, outcomes {s['outcomes']}"
            out[f"soak.{pacing}.answered_rounds"] = {
                "value": round(s["answered_rate"] * n), "unit": "rounds", "baseline": n,
                "ratio": s["answered_rate"], "note": note}
            out[f"soak.{pacing}.held_rounds"] = {
                "value": round(s["success_rate"] * n), "unit": "rounds", "baseline": n,
                "ratio": s["success_rate"], "note": note}
            out[f"soak.{pacing}.rss_growth_max"] = {
                "value": s["rss_growth_max"], "unit": "fraction", "baseline": RSS_BUDGET,
                "ratio": None, "note": f"largest node RSS growth after round 1; {note}"}
            out[f"soak.{pacing}.wall_per_round_s"] = {
                "value": s["wall_per_round_s"]["median"], "unit": "s", "baseline": None,
                "ratio": None, "note": f"median; {note}"}
            msgs = s["messages"]
            out[f"soak.{pacing}.received_messages"] = {
                "value": msgs["announced_total"] - msgs["lost_total"], "unit": "messages",
                "baseline": msgs["announced_total"], "ratio": None,
                "note": f"{msgs['lost_total']} lost in {msgs['ticks']} ticks; {note}"}
    base = _in_process_round_s()
    for pacing in ("lockstep", "realtime"):
        entry = out[f"soak.{pacing}.wall_per_round_s"]
        entry["baseline"] = base
        entry["note"] += f"; baseline: one in-process surface_grasp trial, {base:.1f} s"
    return out


if __name__ == "__main__":
    print(run())
