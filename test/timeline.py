"""Per-test timeline of a suite run: which worker ran which test, when, and at what CPU cost.

With GRASP_TEST_TIMELINE=DIR (`make test` sets it), every pytest process (each xdist worker, or
the only one) writes one tab-separated line per test to DIR/<worker>.tsv: node id, start and
end (wall clock, s), CPU seconds of the process and of its reaped children (graph nodes, trial
pools, CLI subprocesses) over the test. A module fixture counts towards the test that set it
up or tore it down. The controlling process prints a summary at the end: per worker its span,
its time in tests and its CPU, and how long the first worker to finish waited for the last
(the tail). On this 2-core machine the suite is CPU-bound, so the CPU column says where the
time goes whatever else loads the machine (issue #12 part 6); the wall columns hold on a
quiet machine only.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

ENV = "GRASP_TEST_TIMELINE"
_out = None  # this process's open timeline file


def _dir() -> Path | None:
    d = os.environ.get(ENV)
    return Path(d) if d else None


def is_worker(config) -> bool:
    """An xdist worker's config (the controlling or only process has no `workerinput`)."""
    return hasattr(config, "workerinput")


def configure(config) -> None:
    """Controller: an empty DIR for this run (workers start after this)."""
    d = _dir()
    if d is None or is_worker(config):
        return
    d.mkdir(parents=True, exist_ok=True)
    for old in d.glob("*.tsv"):
        old.unlink()


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item, nextitem):
    global _out
    d = _dir()
    if d is None:
        return (yield)
    if _out is None:
        worker = os.environ.get("PYTEST_XDIST_WORKER", "main")
        _out = open(d / f"{worker}.tsv", "a", buffering=1)  # held for the run: one line per test
    t0, c0 = time.time(), os.times()
    try:
        return (yield)
    finally:
        t1, c1 = time.time(), os.times()
        own = (c1.user - c0.user) + (c1.system - c0.system)
        children = (c1.children_user - c0.children_user) + (c1.children_system
                                                            - c0.children_system)
        _out.write(f"{item.nodeid}\t{t0:.3f}\t{t1:.3f}\t{own:.2f}\t{children:.2f}\n")


def summary_lines(d: Path) -> list[str]:
    """Per worker: span, time in tests, CPU; then the tail (module doc)."""
    spans = {}
    lines = []
    for path in sorted(d.glob("*.tsv")):
        rows = [ln.split("\t") for ln in path.read_text().splitlines() if ln.count("\t") == 4]
        if not rows:
            continue
        start, end = min(float(r[1]) for r in rows), max(float(r[2]) for r in rows)
        busy = sum(float(r[2]) - float(r[1]) for r in rows)
        own, children = sum(float(r[3]) for r in rows), sum(float(r[4]) for r in rows)
        spans[path.stem] = (start, end)
        lines.append(f"{path.stem}: {len(rows)} tests, span {end - start:.0f} s, in tests "
                     f"{busy:.0f} s, CPU {own + children:.1f} s ({own:.1f} own + "
                     f"{children:.1f} children)")
    if len(spans) > 1:
        ends = sorted(end for _, end in spans.values())
        lines.append(f"tail: the first worker finished {ends[-1] - ends[0]:.0f} s before the "
                     "last")
    return lines


def terminal_summary(terminalreporter, config) -> None:
    d = _dir()
    if d is None or is_worker(config) or not d.is_dir():
        return
    terminalreporter.write_sep("-", f"test timeline ({d})")
    for line in summary_lines(d):
        terminalreporter.write_line(line)
