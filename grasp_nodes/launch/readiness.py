"""Readiness: wait until every node of a graph is visible in the ROS graph with its declared
topics and services, and every declared `advancing` tick topic moves, or fail naming exactly
what is missing.

Visibility says a node has created its endpoints, not that DDS delivers between them: a
writer and a reader match on each side separately, and under load one side has been seconds
behind the other (session 11: a fresh graph whose executor heard no /contacts for 2.8 s; a
use_sim_time run that saw 13 idle ticks in a wait that usually sees hundreds). An advancing
tick (two ticks of one epoch delivered to the probe) means the lockstep loop went round:
simulator -> detector -> executor -> simulator each delivered.
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from functools import partial

import rclpy
import rclpy.executors
from rclpy.signals import SignalHandlerOptions

from grasp_nodes.core.errors import GraspNodesError
from grasp_nodes.launch.environment import apply_dds_env_here
from grasp_nodes.launch.graph import NodeSpec

POLL_PERIOD_S = 0.1
SPINS_PER_VIEW = 20  # callbacks taken per poll: a few ticks suffice to see one advance


class ReadinessTimeoutError(GraspNodesError, TimeoutError):
    """Some nodes, topics or services did not appear within the timeout."""

    def __init__(self, timeout: float, missing: list[str]) -> None:
        self.missing = missing
        super().__init__(
            f"graph not ready after {timeout:.1f} s; missing: " + "; ".join(missing)
        )


class NodeDiedError(GraspNodesError, RuntimeError):
    """A node process exited while the graph was starting or running."""

    def __init__(self, node: str, returncode: int, detail: str = "") -> None:
        self.node = node
        self.returncode = returncode
        super().__init__(f"node {node!r} died with {describe_exit(returncode)}{detail}")


def describe_exit(returncode: int) -> str:
    """'exit code 3' or 'exit code -9 (SIGKILL)'."""
    if returncode < 0:
        try:
            return f"exit code {returncode} ({signal.Signals(-returncode).name})"
        except ValueError:
            pass
    return f"exit code {returncode}"


@dataclass
class GraphView:
    """What the ROS graph shows right now."""

    nodes: set[str]  # fully qualified node names
    topics: set[str]
    services: set[str]
    advanced: set[str] = field(default_factory=set)  # tick topics seen to advance


def missing_items(specs: Iterable[NodeSpec], view: GraphView) -> list[str]:
    """Human-readable list of what the graph still lacks for these nodes."""
    missing = []
    for spec in specs:
        if spec.fqn not in view.nodes:
            missing.append(f"node {spec.fqn}")
        topics = [t for t in map(spec.resolve, spec.wait_topics) if t not in view.topics]
        services = [s for s in map(spec.resolve, spec.wait_services) if s not in view.services]
        if topics:
            missing.append(f"topic(s) {', '.join(topics)} of {spec.name}")
        if services:
            missing.append(f"service(s) {', '.join(services)} of {spec.name}")
        still = [t for t in map(spec.resolve, spec.wait_advancing) if t not in view.advanced]
        if still:
            missing.append(f"advancing tick(s) on {', '.join(still)} (the loop of "
                           f"{spec.name} has not gone round)")
    return missing


def advancing_topics(specs: Iterable[NodeSpec]) -> list[str]:
    """Every resolved `wait_for.advancing` topic of `specs`."""
    return sorted({spec.resolve(t) for spec in specs for t in spec.wait_advancing})


class TickWatch:
    """The SimTick topics a probe listens to, and which of them advanced (two distinct ticks
    of one epoch arrived)."""

    def __init__(self, node, topics: Iterable[str]) -> None:
        from grasp_interfaces.msg import SimTick  # the graph's own interface package

        self._seen: dict[str, set[tuple[int, int]]] = {t: set() for t in topics}
        self._subs = [node.create_subscription(SimTick, t, partial(self._on_tick, t), 50)
                      for t in self._seen]

    def _on_tick(self, topic: str, msg) -> None:
        self._seen[topic].add((int(msg.epoch), int(msg.tick)))

    def advanced(self) -> set[str]:
        out = set()
        for topic, seen in self._seen.items():
            epochs = [e for e, _ in seen]
            if any(epochs.count(e) >= 2 for e in set(epochs)):
                out.add(topic)
        return out


class GraphProbe:
    """A hidden-ish rclpy node in its own context on the graph's domain, for graph queries."""

    def __init__(self, domain_id: int, advancing: Iterable[str] = ()) -> None:
        """`advancing`: SimTick topics to watch for GraphView.advanced (spun in view())."""
        apply_dds_env_here()  # effective if this process has not used DDS yet
        self.context = rclpy.Context()
        rclpy.init(
            args=[], context=self.context, domain_id=domain_id,
            signal_handler_options=SignalHandlerOptions.NO,
        )
        self.node = rclpy.create_node(
            f"_grasp_launch_probe_{os.getpid()}", context=self.context,
            start_parameter_services=False, enable_rosout=False,
        )
        advancing = list(advancing)
        self._ticks = TickWatch(self.node, advancing) if advancing else None
        self._executor = None
        if self._ticks is not None:
            self._executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
            self._executor.add_node(self.node)

    def view(self) -> GraphView:
        nodes = {
            f"{ns.rstrip('/')}/{name}" for name, ns in self.node.get_node_names_and_namespaces()
        }
        topics = {name for name, _ in self.node.get_topic_names_and_types()}
        services = {name for name, _ in self.node.get_service_names_and_types()}
        advanced = set()
        if self._ticks is not None:
            for _ in range(SPINS_PER_VIEW):  # take what arrived since the last poll
                self._executor.spin_once(timeout_sec=0.0)
            advanced = self._ticks.advanced()
        return GraphView(nodes=nodes, topics=topics, services=services, advanced=advanced)

    def close(self) -> None:
        if self._executor is not None:
            self._executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        if self.context.ok():
            self.context.shutdown()


def wait_until_ready(
    specs: Iterable[NodeSpec],
    view: Callable[[], GraphView],
    timeout: float,
    check_alive: Callable[[], None] = lambda: None,
) -> None:
    """Poll `view` until nothing is missing; `check_alive` raises if a node died meanwhile."""
    specs = list(specs)
    deadline = time.monotonic() + timeout
    while True:
        check_alive()
        missing = missing_items(specs, view())
        if not missing:
            return
        if time.monotonic() >= deadline:
            raise ReadinessTimeoutError(timeout, missing)
        time.sleep(POLL_PERIOD_S)
