"""Pytest fixtures that start graphs through grasp_nodes.launch and always tear them down.

Use from a test module with `from launch_fixtures import *  # noqa: F403` or by listing the
fixtures in a conftest's `pytest_plugins = ["launch_fixtures"]`.

- `ros_domain` (session): a ROS_DOMAIN_ID claimed exclusively for this test session (flock, so
  parallel sessions never share one); exported to this process with the loopback DDS profile
  before any rclpy use here.
- `start_graph` (function): `start_graph(graph, composed=False, **kw) -> Running`; every graph
  started is stopped at teardown, also when the test fails or times out, and any process still
  alive after that is killed (and reported as a failure).
- `start_module_graph` (module): the same for a graph the tests of one module share (stopped
  after the module's last test).
- `ros_probe` (function): an rclpy node on the session domain in its own context, with
  `wait_for_message` and `call` helpers that loop `spin_once(timeout_sec=...)` (the wheels'
  spin_until_future_complete defects, ros2-on-pip.md).
- `load_plan_scene(probe, plan)`: a trial plan's scene on a running graph through
  /sim/load_scene, so the tests of a module share one graph (issue #12) and each still starts
  from the scene a fresh `trial_graph(plan)` launch would have (test_back_to_back_trials.py
  checks that a loaded scene gives a fresh graph's result).
"""

from __future__ import annotations

import dataclasses
import os
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import psutil
import pytest

from grasp_nodes.launch import GraphSpec, Running, claim_domain_id, launch
from grasp_nodes.launch.environment import apply_dds_env_here

TEST_DIR = Path(__file__).resolve().parent

__all__ = ["TEST_DIR", "RosProbe", "claimed_domain", "load_plan_scene", "ros_domain",
           "ros_probe", "start_graph", "start_module_graph"]


@contextmanager
def claimed_domain() -> Iterator[int]:
    """A claimed ROS_DOMAIN_ID, set in this process' environment for the block (graphs it
    launches inherit it), released and the old value restored after, also on failure."""
    claim = claim_domain_id()
    previous = os.environ.get("ROS_DOMAIN_ID")
    os.environ["ROS_DOMAIN_ID"] = str(claim.id)
    try:
        yield claim.id
    finally:
        claim.release()
        if previous is None:
            os.environ.pop("ROS_DOMAIN_ID", None)
        else:
            os.environ["ROS_DOMAIN_ID"] = previous


@pytest.fixture(scope="session")
def ros_domain():
    with claimed_domain() as domain_id:
        apply_dds_env_here()
        yield domain_id


def with_test_env(graph: GraphSpec, domain_id: int) -> GraphSpec:
    """The graph on the session domain, with test/ importable in its processes."""
    env = dict(graph.env)
    paths = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
    if str(TEST_DIR) not in paths:
        paths.insert(0, str(TEST_DIR))
    env["PYTHONPATH"] = os.pathsep.join(paths)
    return dataclasses.replace(graph, domain_id=domain_id, env=env)


def _graph_starter(ros_domain: int):
    """(start, stop_all): graphs started with `start` are stopped by `stop_all`, which kills
    and reports whatever is still alive after that."""
    started: list[Running] = []

    def start(graph: GraphSpec, **kwargs: Any) -> Running:
        kwargs.setdefault("sigint_grace", 5.0)
        running = launch(with_test_env(graph, ros_domain), **kwargs)
        started.append(running)
        return running

    def stop_all() -> None:
        leftovers = []
        for running in started:
            running.stop()
            for pid in running.all_pids():
                if _alive(pid):
                    leftovers.append(pid)
                    psutil.Process(pid).kill()
        assert not leftovers, f"processes left running after teardown: {leftovers}"

    return start, stop_all


@pytest.fixture
def start_graph(ros_domain):
    start, stop_all = _graph_starter(ros_domain)
    yield start
    stop_all()


@pytest.fixture(scope="module")
def start_module_graph(ros_domain):
    start, stop_all = _graph_starter(ros_domain)
    yield start
    stop_all()


def stacks(pids: list[int]) -> str:
    """Every thread's Python and native stack of each process (py-spy dump), for a test's
    failure message: what a process that should have exited is waiting on."""
    import shutil
    import subprocess

    spy = shutil.which("py-spy") or str(Path(sys.executable).with_name("py-spy"))
    out = []
    for pid in pids:
        try:
            done = subprocess.run([spy, "dump", "--native", "--pid", str(pid)],
                                  capture_output=True, text=True, timeout=60)
            out.append(done.stdout + done.stderr)
        except (OSError, subprocess.SubprocessError) as exc:
            out.append(f"pid {pid}: no stacks ({exc})")
    return "\n".join(out)


def _alive(pid: int) -> bool:
    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


class RosProbe:
    """A test-side node on the session domain."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        self.context = rclpy.Context()
        rclpy.init(args=[], context=self.context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(f"test_probe_{os.getpid()}", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, done, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while not done() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)
        return done()

    def wait_for_message(self, msg_type: type, topic: str, timeout: float = 10.0):
        """The first message on `topic` (None if none arrived within `timeout`)."""
        received = []
        sub = self.node.create_subscription(msg_type, topic, received.append, 10)
        try:
            self.spin_until(lambda: bool(received), timeout)
        finally:
            self.node.destroy_subscription(sub)
        return received[0] if received else None

    def call(self, srv_type: type, name: str, request: Any, timeout: float = 10.0):
        """Call a service (None if it was not there or did not answer within `timeout`)."""
        client = self.node.create_client(srv_type, name)
        try:
            if not self.spin_until(client.service_is_ready, timeout):
                return None
            future = client.call_async(request)
            self.spin_until(future.done, timeout)
            return future.result() if future.done() else None
        finally:
            self.node.destroy_client(client)

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        if self.context.ok():
            self.context.shutdown()


@pytest.fixture
def ros_probe(ros_domain):
    probe = RosProbe(ros_domain)
    try:
        yield probe
    finally:
        probe.close()


def load_plan_scene(probe: RosProbe, plan) -> None:
    """/sim/load_scene with the scene `trial_graph(plan)` launches (hand, arm and its start,
    object and mount, seed; the object at its spec's pose); fails the test if refused."""
    from grasp_interfaces.msg import SceneSpec
    from grasp_interfaces.srv import LoadScene

    scene = SceneSpec(hand=plan.hand, arm=plan.arm, arm_start=[float(v) for v in plan.start],
                      seed=int(plan.seed))
    scene.object.spec, scene.object.mount = plan.object_spec, plan.mount
    loaded = probe.call(LoadScene, "/sim/load_scene", LoadScene.Request(scene=scene), 60.0)
    assert loaded is not None and loaded.success, loaded
