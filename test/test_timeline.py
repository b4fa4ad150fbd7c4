"""test/timeline.py: the per-test lines and the run's summary (per worker, and the tail)."""

from __future__ import annotations

import pytest
import timeline

pytestmark = pytest.mark.unit


def test_summary_per_worker_and_the_tail(tmp_path):
    (tmp_path / "gw0.tsv").write_text("a.py::t1\t100.0\t110.0\t4.00\t2.50\n"
                                      "a.py::t2\t110.0\t130.0\t1.00\t10.00\n")
    (tmp_path / "gw1.tsv").write_text("b.py::t\t100.5\t121.0\t20.00\t0.00\n"
                                      "a torn line\n")
    lines = timeline.summary_lines(tmp_path)
    assert lines == [
        "gw0: 2 tests, span 30 s, in tests 30 s, CPU 17.5 s (5.0 own + 12.5 children)",
        "gw1: 1 tests, span 20 s, in tests 20 s, CPU 20.0 s (20.0 own + 0.0 children)",
        "tail: the first worker finished 9 s before the last"]


def test_one_process_has_no_tail(tmp_path):
    (tmp_path / "main.tsv").write_text("a.py::t\t1.0\t3.0\t1.00\t0.00\n")
    assert timeline.summary_lines(tmp_path) == [
        "main: 1 tests, span 2 s, in tests 2 s, CPU 1.0 s (1.0 own + 0.0 children)"]


def test_a_run_writes_its_lines_when_asked(tmp_path):
    """With GRASP_TEST_TIMELINE set, a pytest run writes one line per test and the summary."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    (tmp_path / "conftest.py").write_text(
        "import timeline\n"
        "from timeline import pytest_runtest_protocol  # noqa: F401\n"
        "def pytest_configure(config):\n    timeline.configure(config)\n"
        "def pytest_terminal_summary(terminalreporter, config):\n"
        "    timeline.terminal_summary(terminalreporter, config)\n")
    (tmp_path / "test_two.py").write_text("def test_a():\n    pass\n\n"
                                          "def test_b():\n    pass\n")
    out_dir = tmp_path / "tl"
    env = {**os.environ, timeline.ENV: str(out_dir),
           "PYTHONPATH": str(Path(timeline.__file__).parent)}
    env.pop("PYTEST_XDIST_WORKER", None)
    run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                          "-p", "no:xdist", "test_two.py"], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    rows = [ln.split("\t") for ln in (out_dir / "main.tsv").read_text().splitlines()]
    assert [r[0] for r in rows] == ["test_two.py::test_a", "test_two.py::test_b"]
    assert all(float(r[2]) >= float(r[1]) and float(r[3]) >= 0 for r in rows)
    assert "test timeline" in run.stdout and "main: 2 tests, span" in run.stdout, run.stdout
