"""test/suite_watchdog.py and the Makefile's rerun policy: a failure is printed when it
happens; a test stuck where pytest-timeout's signal cannot reach it ends its worker with the
stacks printed and the run goes on; a test that hung once runs again (R), one that hangs twice
and any plain failure fail (stop 28's CI run wedged until its 90-minute limit and printed
nothing about why)."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
import suite_watchdog

pytestmark = pytest.mark.unit

ROOT = Path(__file__).resolve().parents[1]
CONFTEST = """\
import suite_watchdog
pytest_plugins = ("suite_watchdog",)
suite_watchdog.HARD_MARGIN_S = 2.0
suite_watchdog.PROGRESS_PERIOD_S = 0.0
"""
TESTS = """\
import os, signal, time
from pathlib import Path

def _stuck_in_c():
    signal.pthread_sigmask(signal.SIG_BLOCK, [signal.SIGALRM])  # pytest-timeout's alarm is held
    time.sleep(120)

def test_fails():
    assert 1 == 2, "one is not two"

def test_stuck_in_c():
    _stuck_in_c()

def test_stuck_once():
    flag = Path(os.environ["ONCE_FLAG"])
    if not flag.exists():
        flag.write_text("hung")
        _stuck_in_c()

def test_after():
    pass
"""


def _make_rerun_flags() -> list[str]:
    text = (ROOT / "Makefile").read_text()
    flags = re.search(r"^PYTEST_RERUN \?= (.*)$", text, re.M)
    assert flags and "$(PYTEST_RERUN)" in text
    return shlex.split(flags.group(1))


def test_a_stuck_test_ends_its_worker_and_a_test_that_hung_once_reruns(tmp_path):
    (tmp_path / "conftest.py").write_text(CONFTEST)
    (tmp_path / "test_four.py").write_text(TESTS)
    (tmp_path / "pytest.ini").write_text("[pytest]\ntimeout = 1\n")
    env = {**os.environ, "PYTHONPATH": str(Path(suite_watchdog.__file__).parent),
           "ONCE_FLAG": str(tmp_path / "once.flag")}
    env.pop("PYTEST_XDIST_WORKER", None)
    run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                          "-n", "2", *_make_rerun_flags(),
                          "-W", "ignore::pytest.PytestAssertRewriteWarning", "test_four.py"],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=150)
    out = run.stdout
    assert run.returncode == 1, out[-3000:] + run.stderr[-3000:]
    # the failure at once, with its assertion, before the end-of-run FAILURES section; not rerun
    early = out.index("FAILED test_four.py::test_fails (call")
    assert early < out.index("= FAILURES =") and "one is not two" in out[early:early + 600]
    # stuck: the worker ended by the watchdog, the stack on stderr; rerun, stuck again: failed
    assert "RERUN (hung once) test_four.py::test_stuck_in_c" in out
    assert "crashed while running 'test_four.py::test_stuck_in_c'" in out
    assert re.search(r'test_four.py", line \d+ in _stuck_in_c', run.stderr), run.stderr[-3000:]
    # stuck once: rerun and passed; the plain test passed
    assert "RERUN (hung once) test_four.py::test_stuck_once" in out
    assert "FAILED test_four.py::test_stuck_once" not in out
    assert "2 failed, 2 passed, 2 rerun" in out, out[-2000:]
    assert "[progress]" in out and "tests done; running" in out
