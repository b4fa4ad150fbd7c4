"""test/suite_watchdog.py: a failure is printed when it happens, and a test stuck where
pytest-timeout's signal cannot reach it ends its worker with the stacks printed, the run going
on (stop 28's CI run wedged until its 90-minute limit and printed nothing about why)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import suite_watchdog

pytestmark = pytest.mark.unit

CONFTEST = """\
import suite_watchdog
pytest_plugins = ("suite_watchdog",)
suite_watchdog.HARD_MARGIN_S = 2.0
suite_watchdog.PROGRESS_PERIOD_S = 0.0
"""
TESTS = """\
import signal, time

def test_fails():
    assert 1 == 2, "one is not two"

def test_stuck_in_c():
    signal.pthread_sigmask(signal.SIG_BLOCK, [signal.SIGALRM])  # pytest-timeout's alarm is held
    time.sleep(120)

def test_after():
    pass
"""


def test_a_stuck_test_ends_its_worker_and_the_run_goes_on(tmp_path):
    (tmp_path / "conftest.py").write_text(CONFTEST)
    (tmp_path / "test_three.py").write_text(TESTS)
    (tmp_path / "pytest.ini").write_text("[pytest]\ntimeout = 1\n")
    env = {**os.environ, "PYTHONPATH": str(Path(suite_watchdog.__file__).parent)}
    env.pop("PYTEST_XDIST_WORKER", None)
    run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                          "-n", "1", "-W", "ignore::pytest.PytestAssertRewriteWarning",
                          "test_three.py"], cwd=tmp_path, env=env, capture_output=True,
                         text=True, timeout=100)
    out = run.stdout
    assert run.returncode == 1, out[-3000:] + run.stderr[-3000:]
    # the failure at once, with its assertion, before the end-of-run FAILURES section
    early = out.index("FAILED test_three.py::test_fails (call")
    assert early < out.index("= FAILURES =") and "one is not two" in out[early:early + 600]
    # the stuck test: its worker ended by the watchdog, its stack on stderr, the next test run
    assert "crashed while running 'test_three.py::test_stuck_in_c'" in out
    assert "test_three.py\", line 8 in test_stuck_in_c" in run.stderr, run.stderr[-3000:]
    assert "2 failed, 1 passed" in out
    assert "[progress]" in out and "tests done; running" in out
