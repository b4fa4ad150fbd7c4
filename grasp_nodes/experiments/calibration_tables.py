"""Tables 3.1 and 3.2 beside the simulation: the ch. 3 calibration errors, thesis vs ours (#13).

The protocol is fixed in advance (issue #13: "cells the thesis ran once get at least 3 seeds"):
seeds 1, 2, 3 and 2000 samples per run, the numbers `grasp calibrate-flexure --simulate 2000
--seed S` uses everywhere else (config/flexure_calibration.yaml, docs/status.md). Per seed one
simulated unit (sim_bridge.sensors.flexure_optics: the unit's manufacturing spread and its
noise are drawn from the seed) gets a calibration run, the thesis' first-order fit, and a
second, held-out run of the same unit on which the errors are measured: exactly what the CLI
does for that seed, so every number here is one `grasp calibrate-flexure` command away.

Runs: the phototransistor rig on the thesis' string (§3.2.2, Table 3.1's protocol) and on the
pure-moment sweeps (stricter: lateral and twist independent; kept beside it because it is the
shipped calibration and shows what the optics alone resolve), and the fibre joint on its own
§3.3.3 protocol (pure moments about x and y, Table 3.2).

The verdict is one-sided, as the issue states it ("separates lateral from twist at least as
well as Table 3.1 (within 2x)"): an error cell is within 2x when the worst of the three seeds
is at most twice the thesis' value. A cell below half the thesis' value is marked so (it is
within the bound, but the simulated rig is cleaner than the bench: an exact tracker against
TrakSTAR's 0.5 deg, no viscoelastic hysteresis). Ranges are the loading's extent, an input of
the run: shown beside the thesis', not judged.

`write_tables(DIR)` writes DIR/tables.json (`grasp reproduce ch3-calibration --out
DIR/ch3-calibration`, and `grasp reproduce all`); `experiments.report` reads it back. numpy
only; the nine runs take a few seconds.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.flexure_calibration import AXES, AXIS_MODES, THESIS_TABLES
from grasp_nodes.core.flexure_calibration_tool import (
    Recording,
    evaluate,
    report_dict,
    run_calibration,
)
from grasp_nodes.experiments.sweep import write_atomic

NAME = "ch3-calibration"  # the `grasp reproduce` name and DIR/<name> of the tables
TABLES_FILE = "tables.json"
SEEDS = (1, 2, 3)  # fixed in advance (issue #13: at least 3 seeds)
N_SAMPLES = 2000  # per run, as every calibration of this repository
FACTOR = 2.0  # issue #13 "Done when": Tables 3.1 and 3.2 within 2x


@dataclass(frozen=True)
class Run:
    """One protocol of one sensor: what is loaded how, and whether it is the thesis'."""

    sensor: str
    loading: str
    protocol: str  # what the loading is, in the thesis' words where it has them
    thesis_protocol: bool  # the loading the thesis' table was measured with

    @property
    def table(self) -> str:
        return "Table 3.1" if self.sensor == "phototransistor" else "Table 3.2"

    def command(self, seed: int | str = "S") -> str:
        loading = "" if self.loading == "pure_moment" else f" --loading {self.loading}"
        return (f"grasp calibrate-flexure --sensor {self.sensor} --simulate {N_SAMPLES} "
                f"--seed {seed}{loading}")


RUNS = (
    Run("phototransistor", "string",
        "§3.2.2 \"The finger is loaded from the tip using a string\": a string tied at the "
        "tip's centre line pulls in varied directions (flexure_calibration_tool.StringLoading)",
        True),
    Run("phototransistor", "pure_moment",
        "sweeps: each angle alone over Table 3.1's range, then all three drawn independently "
        "(stricter than the thesis: lateral and twist vary independently)", False),
    Run("fibre", "pure_moment",
        "§3.3.3 \"the joint is then loaded with moments around both the x- and y- axes\": "
        "each alone over Table 3.2's range, then both drawn independently", True),
)


def protocol() -> dict:
    """What a tables.json was computed with; a file with another protocol is flagged."""
    return {"seeds": list(SEEDS), "n_samples": N_SAMPLES, "factor": FACTOR,
            "runs": [[r.sensor, r.loading] for r in RUNS]}


# ----------------------------------------------------------------------------- verdict


def verdict(ours: list[float], thesis: float, factor: float = FACTOR) -> dict:
    """One error cell: the worst seed against the thesis' value (module doc: one-sided)."""
    if not ours or thesis <= 0:
        raise ConfigError(f"a verdict needs our values and a positive thesis value, got "
                          f"{ours} vs {thesis}")
    worst = max(ours)
    ratio = worst / thesis
    return {"worst": worst, "ratio": round(ratio, 3), "within": bool(ratio <= factor),
            "below_half": bool(ratio < 1.0 / factor)}


def compare_run(run: Run, by_seed: dict[int, dict]) -> dict:
    """Thesis vs ours for one run, from the per-seed `report_dict`s of its held-out runs."""
    if not by_seed:
        raise ConfigError(f"no seeds for {run.sensor} {run.loading}")
    seeds = sorted(by_seed)
    cells = []
    for axis, mode, t in zip(AXES, AXIS_MODES, THESIS_TABLES[run.sensor], strict=True):
        rows = [by_seed[s][axis] for s in seeds]
        max_err = [r["max_err_deg"] for r in rows]
        rms_err = [r["rms_err_deg"] for r in rows]
        cells.append({
            "axis": axis, "mode": mode, "thesis_axis": t.thesis_axis,
            "thesis": {"range_deg": list(t.range_deg), "max_err_deg": t.max_err_deg,
                       "rms_err_deg": t.rms_err_deg},
            "ours": {"range_deg": [min(r["range_deg"][0] for r in rows),
                                   max(r["range_deg"][1] for r in rows)],
                     "max_err_deg": max_err, "rms_err_deg": rms_err},
            "max_err_deg": verdict(max_err, t.max_err_deg),
            "rms_err_deg": verdict(rms_err, t.rms_err_deg),
        })
    out = {"sensor": run.sensor, "loading": run.loading, "table": run.table,
           "protocol": run.protocol, "thesis_protocol": run.thesis_protocol,
           "command": run.command(), "seeds": {str(s): by_seed[s] for s in seeds},
           "cells": cells,
           "within": sum(c[k]["within"] for c in cells for k in ("max_err_deg", "rms_err_deg")),
           "of": 2 * len(cells)}
    if all("translation_rms_mm" in by_seed[s] for s in seeds):
        # Table 3.2 gives no translation number (Fig. 3.12 plots it): shown, not judged
        out["translation"] = {k: [by_seed[s][k] for s in seeds]
                              for k in ("translation_max_mm", "translation_rms_mm")}
    return out


# ----------------------------------------------------------------------------- simulation


def in_thesis_ranges(sensor: str, theta_xyz: np.ndarray) -> np.ndarray:
    """Samples whose three true angles [rad] all lie inside the thesis' table's ranges."""
    deg = np.degrees(np.asarray(theta_xyz, dtype=float))
    lo = np.array([t.range_deg[0] for t in THESIS_TABLES[sensor]])
    hi = np.array([t.range_deg[1] for t in THESIS_TABLES[sensor]])
    return np.all((deg >= lo) & (deg <= hi), axis=1)


def simulate(run: Run, seed: int, n: int = N_SAMPLES) -> tuple[dict, dict | None]:
    """`report_dict` of `run.command(seed)` (the same unit, runs and fit as the CLI), and the
    same errors over the held-out samples inside the thesis' ranges (None: none are): where
    our loading reaches beyond the table's box, this says what the box alone gives."""
    # the simulated unit; only here (the report reads tables.json and never needs it)
    from sim_bridge.sensors.flexure_units import simulated_unit_runs

    fit_run, held_out = simulated_unit_runs(run.sensor, seed, n, run.loading)
    result = run_calibration(fit_run, run.sensor, evaluation=held_out, verbose=False)
    inside = in_thesis_ranges(run.sensor, held_out.theta_xyz)
    if not inside.any():
        return report_dict(result.report), None
    pos = None if held_out.position_m is None else held_out.position_m[inside]
    sub = Recording(run.sensor, held_out.voltages[inside], held_out.theta_xyz[inside],
                    held_out.joint_length_m, pos)
    return (report_dict(result.report),
            report_dict(evaluate(result.calibration, sub, "(held-out, inside the thesis' "
                                 "ranges)")))


def compute_tables() -> dict:
    """Every run of `RUNS` over `SEEDS`, compared with Tables 3.1/3.2."""
    runs = []
    for r in RUNS:
        got = {s: simulate(r, s) for s in SEEDS}
        out = compare_run(r, {s: full for s, (full, _) in got.items()})
        out["seeds_in_thesis_ranges"] = {str(s): box for s, (_, box) in got.items()}
        runs.append(out)
    return {"protocol": protocol(), "runs": runs}


def write_tables(out_dir: str | Path) -> Path:
    """Compute the tables and write out_dir/tables.json; returns its path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / TABLES_FILE
    write_atomic(path, json.dumps(compute_tables(), indent=1, ensure_ascii=False) + "\n")
    return path


def load_tables(path: str | Path) -> dict | None:
    """A tables.json, or None when there is none (not run yet)."""
    path = Path(path)
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text())
    except ValueError as exc:
        raise ConfigError(f"cannot read {path}: {exc}") from exc
    if not isinstance(data, dict) or not isinstance(data.get("runs"), list):
        raise ConfigError(f"{path} is not a {TABLES_FILE} of {NAME}")
    return data


def is_current(tables: dict | None) -> bool:
    """Was `tables` computed with this module's protocol (seeds, samples, runs)?"""
    return tables is not None and tables.get("protocol") == protocol()


__all__ = ["FACTOR", "NAME", "N_SAMPLES", "RUNS", "SEEDS", "TABLES_FILE", "Run", "compare_run",
           "compute_tables", "in_thesis_ranges", "is_current", "load_tables", "protocol",
           "simulate", "verdict", "write_tables"]
