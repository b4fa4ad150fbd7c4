"""ROS names of one graph: relative topic/service names, namespaces and TF frame prefixes.

ROS convention (REP 135, design.md "Names"): a node creates its topics, services and actions
under relative names ("hand/piezo"), which resolve in its namespace: /hand/piezo in a graph
started without one, /left/hand/piezo under `namespace:=left`. Only names that are global by
convention stay absolute: /clock, /tf, /tf_static, /diagnostics, /parameter_events, /rosout.
TF frames have no namespace; two robots on one /tf tell their frames apart by a prefix
(robot_state_publisher's `frame_prefix`, "left/"), given to every node that names frames.

The stream keys of the graph (ros_conversions.TOPICS: SimTick.topics, stale_inputs, bag
topics) are the names without a namespace, so they do not change with it; a client outside
the graph (skill_client, a trial, a test probe) joins them to the graph's namespace with
`in_namespace`.

Pure strings, no rclpy: the viewer layer and the launchers use it too.
"""

from __future__ import annotations

import re

from grasp_nodes.core.errors import ConfigError

_TOKEN_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def relative(name: str) -> str:
    """The relative form of a stream key or default name: '/hand/piezo' -> 'hand/piezo'."""
    return name.lstrip("/")


def normalise_namespace(namespace: str) -> str:
    """'' or '/' -> ''; 'left', '/left/', '/a/b' -> '/left', '/a/b'; ConfigError if a token
    is not a ROS name ([A-Za-z_][A-Za-z0-9_]*)."""
    if not isinstance(namespace, str):
        raise ConfigError(f"namespace must be a string, got {namespace!r}")
    ns = namespace.strip("/")
    if not ns:
        return ""
    for token in ns.split("/"):
        if not _TOKEN_RE.match(token):
            raise ConfigError(f"namespace {namespace!r} is not a valid ROS namespace "
                              "(tokens [A-Za-z_][A-Za-z0-9_]*)")
    return "/" + ns


def in_namespace(name: str, namespace: str) -> str:
    """The absolute name of one of the graph's names (a stream key or default name, with or
    without its '/') in `namespace`: ('/hand/piezo', 'left') -> '/left/hand/piezo', with
    namespace '' -> '/hand/piezo'. Not for the global names (/clock, /tf, ...), which no
    namespace changes."""
    return f"{normalise_namespace(namespace)}/{relative(name)}"


def frame_prefix(text: str) -> str:
    """A frame prefix as robot_state_publisher's `frame_prefix` uses it ('left/'): 'left',
    'left/', '/left' -> 'left/'; '' or '/' -> '' (tf2 frame ids have no leading '/')."""
    if not isinstance(text, str):
        raise ConfigError(f"frame_prefix must be a string, got {text!r}")
    body = text.strip("/")
    return f"{body}/" if body else ""

