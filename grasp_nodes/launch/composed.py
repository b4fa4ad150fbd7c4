"""Composed mode: all nodes of a graph in one process, spun together on one EventsExecutor.

The launcher (`launch(graph, composed=True)`) starts this module's `main` in one child process
with a YAML list of {name, entry, ros_args}. Each entry must resolve to a composable class
(see `component.resolve_node_class`); it is built as
`Class(cli_args=["--ros-args", *ros_args], use_global_arguments=False)`, so each node gets its
own name, namespace, parameter files and remaps exactly as in process mode.

rclpy has no intra-process shortcut: composed nodes still talk through DDS (loopback UDP) and
share one GIL, so composing saves processes and start-up time, not per-message cost
(ros2-on-pip.md). Respawn does not apply here; the process is required if any node is.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.launch.component import resolve_node_class
from grasp_nodes.nodes.runtime import spin_nodes


def node_factories(items: list[dict[str, Any]]) -> list[Callable[[], Any]]:
    """One zero-argument constructor per node; ConfigError if an entry is not composable."""
    factories = []
    for item in items:
        cls = resolve_node_class(item["entry"])
        cli_args = ["--ros-args", *item.get("ros_args", [])]

        def make(cls: type = cls, cli_args: list[str] = cli_args) -> Any:
            return cls(cli_args=cli_args, use_global_arguments=False)

        factories.append(make)
    return factories


def main(argv: list[str] | None = None) -> int:
    """Entry of the composed process: argv = [spec.yaml]."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if len(argv) != 1:
        print("usage: composed SPEC.yaml", file=sys.stderr)
        return 2
    try:
        items = yaml.safe_load(Path(argv[0]).read_text())
        if not isinstance(items, list) or not items:
            raise ConfigError(f"{argv[0]}: expected a non-empty list of nodes")
        factories = node_factories(items)
    except (OSError, yaml.YAMLError, ConfigError) as exc:
        print(f"composed: {exc}", file=sys.stderr)
        return 2
    names = ", ".join(item["name"] for item in items)
    print(f"composed: spinning {names} on one EventsExecutor", flush=True)
    return spin_nodes(factories, args=["--ros-args"])
