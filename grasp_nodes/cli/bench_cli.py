"""`grasp bench compare A B`: how every benchmark ratio moved between two bench/results.json.

Every entry of a results file (bench/run.py) is a figure measured against a baseline in the
same run; its ``ratio`` is what compares across machines and loads. The comparison prints each
entry's ratio in A and in B and their quotient B/A (> 1: B's ratio is larger; whether larger is
better depends on the entry, see its note), then the entries only one file has.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from grasp_nodes.core.errors import ConfigError


def add_bench_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="benchmark records (bench/results.json)",
                       description="Work with benchmark results written by `make bench`.")
    bench_sub = p.add_subparsers(dest="bench_command", metavar="SUBCOMMAND")
    c = bench_sub.add_parser("compare", help="ratio changes between two results files",
                             description=__doc__.splitlines()[0])
    c.add_argument("a", metavar="A", help="the earlier results.json")
    c.add_argument("b", metavar="B", help="the later results.json")
    c.add_argument("--json", action="store_true", help="print the rows as JSON")
    c.set_defaults(func=_compare)
    p.set_defaults(func=lambda _args: p.print_help() or 2)


def load_bench_results(path: str | Path) -> dict[str, dict]:
    """{entry: {"value", "unit", "baseline", "ratio", "note", ...}}; ConfigError naming the
    file if it is missing, not JSON or not a results file."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ConfigError(f"cannot read benchmark results {path}: {exc}") from None
    if not isinstance(data, dict) or not all(isinstance(v, dict) for v in data.values()):
        raise ConfigError(f"{path} is no benchmark results file ({{entry: {{ratio, ...}}}})")
    return data


def _ratio(entry: dict) -> float | None:
    r = entry.get("ratio")
    return float(r) if isinstance(r, int | float) and math.isfinite(r) else None


def compare(a: dict[str, dict], b: dict[str, dict]) -> list[dict]:
    """One row per entry name: ratio in A and B, their quotient (None when either is absent or
    the A ratio is 0), and where the entry appears ("both", "only A", "only B")."""
    rows = []
    for name in sorted(set(a) | set(b)):
        ra = _ratio(a[name]) if name in a else None
        rb = _ratio(b[name]) if name in b else None
        where = "both" if name in a and name in b else ("only A" if name in a else "only B")
        change = rb / ra if ra and rb is not None else None
        unit = (b.get(name) or a.get(name) or {}).get("unit", "")
        rows.append({"name": name, "ratio_a": ra, "ratio_b": rb, "change": change,
                     "where": where, "unit": unit})
    return rows


def format_rows(rows: list[dict]) -> str:
    def num(v: float | None) -> str:
        return "-" if v is None else f"{v:.3g}"

    width = max([len(r["name"]) for r in rows] + [5])
    lines = [f"{'entry':<{width}}  {'ratio A':>9}  {'ratio B':>9}  {'B/A':>7}"]
    for r in rows:
        flag = "" if r["where"] == "both" else f"  ({r['where']})"
        lines.append(f"{r['name']:<{width}}  {num(r['ratio_a']):>9}  {num(r['ratio_b']):>9}  "
                     f"{num(r['change']):>7}{flag}")
    return "\n".join(lines)


def _compare(args: argparse.Namespace) -> int:
    rows = compare(load_bench_results(args.a), load_bench_results(args.b))
    print(json.dumps(rows, indent=1) if args.json else format_rows(rows))
    return 0
