"""Run every benchmark in bench/ and write bench/results.json.

Each `bench/bench_*.py` exposes `run() -> dict[str, dict]` whose entries have the shape
{"value": x, "unit": "...", "baseline": y, "ratio": x / y, "note": "..."}: every figure is
measured against a baseline in the same run, so results compare across machines and loads.
A benchmark that fails is reported in the output (with its error) instead of stopping the rest.

Every run also appends one line to bench/history.jsonl (``--history``): the commit (and whether
the tree had uncommitted changes), the UTC date, the machine's load average at start and end
(the figures are ratios against same-run baselines, but a loaded machine still moves them), the
benchmarks run and every entry's ratio. `grasp bench compare A B` prints the ratio changes
between two results files.
"""

from __future__ import annotations

import argparse
import datetime
import importlib.util
import json
import math
import os
import subprocess
import sys
import time
import traceback
from pathlib import Path

BENCH_DIR = Path(__file__).resolve().parent
REQUIRED_KEYS = {"value", "unit", "baseline", "ratio", "note"}


def _load(path: Path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[path.stem] = module
    spec.loader.exec_module(module)
    return module


def _check(name: str, entry: dict) -> dict:
    missing = REQUIRED_KEYS - set(entry)
    if missing:
        raise ValueError(f"benchmark entry {name!r} lacks {sorted(missing)}")
    base = entry["baseline"]
    if entry.get("ratio") is None and base:
        entry["ratio"] = entry["value"] / base
    for key in ("value", "baseline", "ratio"):
        if isinstance(entry[key], float) and not math.isfinite(entry[key]):
            entry[key] = None
    return entry


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(["git", *args], cwd=BENCH_DIR, capture_output=True, text=True,
                             timeout=30, check=True)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip()


def _load_average() -> list[float] | None:
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except OSError:
        return None


def history_line(results: dict[str, dict], out: str, only: list[str] | None,
                 load_start: list[float] | None, started_utc: datetime.datetime) -> dict:
    """One bench/history.jsonl record of a run (see the module docstring)."""
    status = _git("status", "--porcelain", "--untracked-files=no")
    return {
        "commit": _git("rev-parse", "HEAD"),
        "dirty": None if status is None else bool(status),
        "date": started_utc.isoformat(timespec="seconds"),
        "duration_s": round((datetime.datetime.now(datetime.UTC) - started_utc)
                            .total_seconds(), 1),
        "load_average_start": load_start, "load_average_end": _load_average(),
        "cpus": os.cpu_count(), "results": str(out), "only": only,
        "ratios": {name: r.get("ratio") for name, r in sorted(results.items())},
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(BENCH_DIR / "results.json"))
    parser.add_argument("--only", nargs="*", default=None,
                        help="module names to run (e.g. bench_transport)")
    parser.add_argument("--history", default=str(BENCH_DIR / "history.jsonl"),
                        help="append one line per run here ('' = do not)")
    args = parser.parse_args(argv)
    started_utc = datetime.datetime.now(datetime.UTC)
    load_start = _load_average()
    results: dict[str, dict] = {}
    failures = 0
    for path in sorted(BENCH_DIR.glob("bench_*.py")):
        if args.only and path.stem not in args.only:
            continue
        started = time.monotonic()
        print(f"[bench] {path.stem} ...", flush=True)
        try:
            entries = _load(path).run()
            load = _load_average()  # the machine's load while this benchmark ran
            for name, entry in entries.items():
                results[name] = _check(name, dict(entry))
                results[name].setdefault("load_average", load)
                r = results[name]
                print(f"  {name}: {r['value']} {r['unit']} (baseline {r['baseline']}, "
                      f"ratio {r['ratio']})", flush=True)
        except Exception as exc:
            failures += 1
            traceback.print_exc()
            results[f"{path.stem}.error"] = {"value": None, "unit": "", "baseline": None,
                                              "ratio": None, "note": f"failed: {exc}"}
        print(f"[bench] {path.stem} done in {time.monotonic() - started:.1f} s", flush=True)
    Path(args.out).write_text(json.dumps(results, indent=2, sort_keys=True) + "\n")
    print(f"[bench] wrote {args.out} ({len(results)} entries, {failures} failed)")
    if args.history:
        line = history_line(results, args.out, args.only, load_start, started_utc)
        with open(args.history, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(line, sort_keys=True) + "\n")
        print(f"[bench] appended a line to {args.history} (load average "
              f"{line['load_average_start']} -> {line['load_average_end']})")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
