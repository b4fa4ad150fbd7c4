"""A suite run that cannot wedge silently: failures shown when they happen, a progress line
now and then, and a hard stop for a test or a worker process that is stuck.

pytest-timeout (setup.cfg `timeout`) fails a test that runs too long by raising in its main
thread, so the test's own clean-up runs; but a main thread blocked inside C (a DDS wait, a
pipe read in an extension) never sees that signal, and a worker whose interpreter cannot exit
(a non-daemon thread left running) is past every test's timeout. Either kept CI waiting until
its 90-minute limit killed the run, printing nothing about the cause (stop 28). So:

- every test also arms `faulthandler.dump_traceback_later(exit=True)` at `timeout` +
  HARD_MARGIN_S: a C watchdog thread that prints every thread's stack to the run's stderr and
  ends the process (xdist reports the worker crashed, names the test and goes on with a new
  worker; the nodes a test started go with it through PR_SET_PDEATHSIG);
- a process that has unconfigured gets EXIT_GRACE_S to exit, else the same dump and exit;
- the controlling process prints each failure's node id and the tail of its report at once
  (the summary at the end is never printed if the run is killed; a rerun is printed the same
  way), a progress line naming the tests running every PROGRESS_PERIOD_S, and, at the end of
  an interrupted run (.ci/run's time guard), the tests that were still running.
"""

from __future__ import annotations

import faulthandler
import os
import sys
import time

import pytest
from timeline import is_worker

HARD_MARGIN_S = 120.0
EXIT_GRACE_S = 120.0
PROGRESS_PERIOD_S = 300.0
REPORT_TAIL_LINES = 25

_stderr = None  # a copy of the run's stderr, made before capturing can redirect fd 2
_config = None
_started = time.monotonic()
_last_progress = _started
_running: dict[str, float] = {}  # node id -> when it started (controller)
_done = 0


def _timeout_s(item) -> float:
    """The item's pytest-timeout limit: its `timeout` mark, else the ini value (0: none)."""
    marker = item.get_closest_marker("timeout")
    value = None
    if marker is not None:
        value = marker.args[0] if marker.args else marker.kwargs.get("timeout")
    try:
        return float(value if value is not None else item.config.getini("timeout") or 0.0)
    except (ValueError, KeyError):
        return 0.0


def pytest_configure(config) -> None:
    global _stderr, _config
    _config = config
    if _stderr is None:
        _stderr = os.fdopen(os.dup(sys.__stderr__.fileno()), "w", buffering=1)


def pytest_unconfigure(config) -> None:
    if _stderr is not None:
        faulthandler.dump_traceback_later(EXIT_GRACE_S, exit=True, file=_stderr)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item, nextitem):
    timeout = _timeout_s(item)
    if timeout <= 0 or _stderr is None:
        return (yield)
    faulthandler.dump_traceback_later(timeout + HARD_MARGIN_S, exit=True, file=_stderr)
    try:
        return (yield)
    finally:
        faulthandler.cancel_dump_traceback_later()


def pytest_runtest_logstart(nodeid, location) -> None:
    if _config is not None and not is_worker(_config):
        _running[nodeid] = time.monotonic()


def pytest_runtest_logreport(report) -> None:
    """Controller: a failure at once; a progress line every PROGRESS_PERIOD_S."""
    global _done, _last_progress
    if _config is None or is_worker(_config):
        return
    tr = _config.pluginmanager.get_plugin("terminalreporter")
    if tr is None:
        return
    if report.when not in ("setup", "call"):  # its teardown, or a crashed worker's report
        _done += 1
        _running.pop(report.nodeid, None)
    if report.failed or report.outcome == "rerun":
        gateway = getattr(getattr(report, "node", None), "gateway", None)
        where = f", {gateway.id}" if gateway is not None else ""
        tr.write_line("")
        tr.write_line(f"{'FAILED' if report.failed else 'RERUN (hung once)'} {report.nodeid} "
                      f"({report.when}, {report.duration:.1f} s{where}); the report's last lines:")
        for line in report.longreprtext.splitlines()[-REPORT_TAIL_LINES:]:
            tr.write_line("    " + line)
    now = time.monotonic()
    if now - _last_progress >= PROGRESS_PERIOD_S:
        _last_progress = now
        running = "; ".join(f"{nodeid} ({now - since:.0f} s)"
                            for nodeid, since in _running.items()) or "nothing"
        tr.write_line("")
        tr.write_line(f"[progress] {(now - _started) / 60:.1f} min: {_done} tests done; "
                      f"running {running}")


def pytest_terminal_summary(terminalreporter, exitstatus, config) -> None:
    """An interrupted run (.ci/run's time guard) names the tests it was still running."""
    if is_worker(config) or not _running:
        return
    now = time.monotonic()
    terminalreporter.write_sep("-", "tests still running when the run ended")
    for nodeid, since in _running.items():
        terminalreporter.write_line(f"{nodeid} (for {now - since:.0f} s)")
