"""Readiness: wait until every node of a graph is visible in the ROS graph with its declared
topics and services, or fail naming exactly what is missing."""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import rclpy
from rclpy.signals import SignalHandlerOptions

from grasp_nodes.core.errors import GraspNodesError
from grasp_nodes.launch.environment import apply_dds_env_here
from grasp_nodes.launch.graph import NodeSpec

POLL_PERIOD_S = 0.1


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
    return missing


class GraphProbe:
    """A hidden-ish rclpy node in its own context on the graph's domain, for graph queries."""

    def __init__(self, domain_id: int) -> None:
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

    def view(self) -> GraphView:
        nodes = {
            f"{ns.rstrip('/')}/{name}" for name, ns in self.node.get_node_names_and_namespaces()
        }
        topics = {name for name, _ in self.node.get_topic_names_and_types()}
        services = {name for name, _ in self.node.get_service_names_and_types()}
        return GraphView(nodes=nodes, topics=topics, services=services)

    def close(self) -> None:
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
