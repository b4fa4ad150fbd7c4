"""`grasp launch` of the default graph stops cleanly: no traceback, no FATAL line, no
"exception was never retrieved", every node exits 0 — also while a skill runs (the simulator
mid-step, the skill executor blocked in its service call) and when a node gets SIGTERM."""

from __future__ import annotations

import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import launch_fixtures
import psutil
import pytest
from grasp_interfaces.msg import SkillFeedback
from grasp_interfaces.srv import RunSkill

from grasp_nodes.launch import child_env

pytestmark = pytest.mark.integration
ros_domain = launch_fixtures.ros_domain
ros_probe = launch_fixtures.ros_probe

ROOT = Path(__file__).resolve().parents[2]
NODES = ("sim_bridge", "contact_detector", "space_sweeper", "skill_executor")
DIRTY = ("Traceback", "FATAL", "never retrieved", "Error occurred", "context is invalid",
         "Exception", "exited with signal", "SIGKILL")


class Launcher:
    """`python -m grasp_nodes.launch config/graph.yaml` (= `grasp launch`) with its output."""

    def __init__(self, domain_id: int) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "grasp_nodes.launch", str(ROOT / "config" / "graph.yaml"),
             "--ready-timeout", "240"], cwd=ROOT, env=child_env(domain_id),
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.lines: list[str] = []
        self._queue: queue.Queue = queue.Queue()
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self) -> None:
        for line in iter(self.proc.stdout.readline, ""):
            self._queue.put(line.rstrip("\n"))

    def _drain(self, timeout: float) -> None:
        try:
            self.lines.append(self._queue.get(timeout=timeout))
        except queue.Empty:
            pass
        while not self._queue.empty():
            self.lines.append(self._queue.get())

    def wait_for(self, text: str, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while not any(text in line for line in self.lines):
            assert self.proc.poll() is None, "launcher exited early:\n" + "\n".join(self.lines)
            assert time.monotonic() < deadline, f"no {text!r}:\n" + "\n".join(self.lines)
            self._drain(0.5)

    def node_pids(self) -> dict[str, int]:
        out = {}
        for child in psutil.Process(self.proc.pid).children(recursive=True):
            line = " ".join(child.cmdline())
            for name in NODES:
                if f"__node:={name}" in line:
                    out[name] = child.pid
        return out

    def finish(self, timeout: float = 60.0) -> int:
        try:
            code = self.proc.wait(timeout=timeout)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
                self.proc.wait()
        self._drain(0.3)
        return code

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


@pytest.fixture
def launcher(ros_domain):
    running = Launcher(ros_domain)
    try:
        yield running
    finally:
        running.kill()  # PR_SET_PDEATHSIG takes the nodes with it


def stop_output(lines: list[str]) -> list[str]:
    """What the graph printed from the stop on (after '[launch] graph ready')."""
    start = max(i for i, line in enumerate(lines) if "[launch] graph ready" in line)
    return lines[start + 1:]


def assert_clean(lines: list[str]) -> None:
    dirty = [line for line in stop_output(lines) if any(word in line for word in DIRTY)
             or ("exited with" in line and not line.endswith("exited with exit code 0"))]
    assert not dirty, "stop output is not clean:\n" + "\n".join(stop_output(lines))


def start_skill(probe) -> None:
    """Start /skills/surface_grasp (perception) and return once it ticks (busy)."""
    busy = []
    sub = probe.node.create_subscription(SkillFeedback, "/skills/state",
                                         lambda m: busy.append(m) if m.busy else None, 10)
    client = probe.node.create_client(RunSkill, "/skills/surface_grasp")
    assert probe.spin_until(client.service_is_ready, 30.0)
    client.call_async(RunSkill.Request())  # answered (refused: shutting down) at the stop
    assert probe.spin_until(lambda: bool(busy), 120.0), "the skill never started ticking"
    probe.node.destroy_subscription(sub)


def test_ctrl_c_while_a_skill_runs_stops_every_node_cleanly(launcher, ros_probe):
    launcher.wait_for("[launch] graph ready", 240.0)
    start_skill(ros_probe)
    pids = launcher.node_pids()
    assert set(pids) == set(NODES), pids
    launcher.proc.send_signal(signal.SIGINT)  # what Ctrl-C delivers to `grasp launch`
    assert launcher.finish() == 0, "\n".join(launcher.lines)
    assert_clean(launcher.lines)
    _, alive = psutil.wait_procs([psutil.Process(p) for p in pids.values()
                                  if psutil.pid_exists(p)], timeout=5.0)
    assert not alive, [p.pid for p in alive]


def test_sigterm_to_every_node_is_a_clean_stop(launcher):
    launcher.wait_for("[launch] graph ready", 240.0)
    time.sleep(1.0)  # let the lockstep ticks flow: callbacks are running when the signal lands
    pids = launcher.node_pids()
    assert set(pids) == set(NODES), pids
    for pid in pids.values():
        psutil.Process(pid).send_signal(signal.SIGTERM)
    # a required node that exits 0 makes the launcher stop the graph and exit 0
    assert launcher.finish() == 0, "\n".join(launcher.lines)
    assert_clean(launcher.lines)
    assert any("finished; stopping the graph" in line for line in launcher.lines)
