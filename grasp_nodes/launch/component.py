"""Resolving graph entry points, and running one in a process (the launcher's child side).

How a node is spun and stopped (one executor factory, one spin period, `node_main`, the stop
signals) is the nodes layer's: `grasp_nodes.nodes.runtime`. This module only turns a graph's
``module:attr`` entry into something to run: a composable rclpy Node class (``module:Class``,
``main.node_class`` of a `node_main` console script, or a module-level NODE_CLASS) or a plain
console-script function.
"""

from __future__ import annotations

import importlib
import sys
from typing import Any

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.nodes.runtime import is_node_class, spin_nodes


def resolve_entry(entry: str) -> Any:
    """Import 'module:attr' and return the attribute (ConfigError if it is not there)."""
    module_name, _, attr = entry.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ConfigError(f"entry {entry!r}: cannot import {module_name!r}: {exc}") from exc
    try:
        return getattr(module, attr)
    except AttributeError:
        raise ConfigError(f"entry {entry!r}: module {module_name!r} has no {attr!r}") from None


def resolve_node_class(entry: str) -> type:
    """The composable class behind an entry: `module:Class`, `main.node_class` or NODE_CLASS."""
    obj = resolve_entry(entry)
    if is_node_class(obj):
        return obj
    candidate = getattr(obj, "node_class", None)
    if candidate is None:
        candidate = getattr(sys.modules[entry.partition(":")[0]], "NODE_CLASS", None)
    if is_node_class(candidate):
        return candidate
    raise ConfigError(
        f"entry {entry!r} is not composable: name an rclpy Node subclass ('module:Class'), or "
        "give the main function a node_class attribute (node_main) or the module a NODE_CLASS"
    )


def run_entry(argv: list[str] | None = None) -> int:
    """Process-mode runner: argv = [entry, ROS args...]; a class is spun, a function called."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv:
        raise ConfigError("run_entry needs an entry 'module:attr'")
    entry, rest = argv[0], argv[1:]
    obj = resolve_entry(entry)
    sys.argv = [entry, *rest]
    if is_node_class(obj):
        return spin_nodes([obj], args=sys.argv)
    if not callable(obj):
        raise ConfigError(f"entry {entry!r} is neither a Node class nor callable")
    result = obj()
    return result if isinstance(result, int) else 0
