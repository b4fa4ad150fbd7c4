"""Message type registry for bags: every ROS type in use -> its .msg text, full schema, hash.

A bag must decode without this package (Foxglove, rosbags, mcap_ros2), so each channel's MCAP
schema embeds the complete `ros2msg` definition: the type's own .msg text followed by every
type it depends on, each after a line of 80 '=' and a `MSG: pkg/Type` line (the rosbag2
convention). Definitions are read from the installed interface packages (`share/<pkg>/msg/*.msg`
under the venv prefix and every AMENT_PREFIX_PATH entry); the RIHS01 type hash comes from the
rosidl-generated `.json` next to it.
"""

from __future__ import annotations

import importlib
import json
import os
import re
import sys
from functools import cache
from pathlib import Path

from grasp_nodes.bag.errors import UnknownTypeError

# Types the grasp graph publishes (docs/design.md, "Topics"); all must have a definition.
TYPES_IN_USE: tuple[str, ...] = (
    "grasp_interfaces/msg/PiezoArray",
    "grasp_interfaces/msg/TaxelArray",
    "grasp_interfaces/msg/FlexureSignals",
    "grasp_interfaces/msg/WrenchBatch",
    "grasp_interfaces/msg/SimTick",
    "grasp_interfaces/msg/ControlCommand",
    "grasp_interfaces/msg/ContactState",
    "grasp_interfaces/msg/MapSnapshot",
    "grasp_interfaces/msg/SkillFeedback",
    "sensor_msgs/msg/JointState",
    "sensor_msgs/msg/Image",
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/PoseArray",
    "visualization_msgs/msg/MarkerArray",
    "rosgraph_msgs/msg/Clock",
)

PRIMITIVES = frozenset(
    "bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 "
    "string wstring".split()
)
SEPARATOR = "=" * 80
_TYPE_RE = re.compile(r"^([A-Za-z0-9_]+)/(?:msg/)?([A-Za-z0-9_]+)$")


def normalize(msgtype: str) -> str:
    """'pkg/Type' or 'pkg/msg/Type' -> 'pkg/msg/Type'; raises UnknownTypeError if malformed."""
    m = _TYPE_RE.match(msgtype.strip())
    if not m:
        raise UnknownTypeError(f"malformed message type {msgtype!r} (want pkg/msg/Type)")
    return f"{m.group(1)}/msg/{m.group(2)}"


def short(msgtype: str) -> str:
    """'pkg/msg/Type' -> 'pkg/Type' (the name used after MSG: in a schema)."""
    pkg, _, name = normalize(msgtype).split("/")
    return f"{pkg}/{name}"


def share_dirs() -> list[Path]:
    """Where interface packages are installed: the venv prefix first, then AMENT_PREFIX_PATH."""
    prefixes = [sys.prefix, *os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)]
    seen: list[Path] = []
    for p in prefixes:
        share = Path(p) / "share" if p else None
        if share is not None and share.is_dir() and share not in seen:
            seen.append(share)
    return seen


def _msg_file(msgtype: str, suffix: str) -> Path:
    pkg, _, name = normalize(msgtype).split("/")
    for share in share_dirs():
        path = share / pkg / "msg" / f"{name}{suffix}"
        if path.is_file():
            return path
    raise UnknownTypeError(f"unknown message type {msgtype!r}: no {pkg}/msg/{name}{suffix} found")


@cache
def definition(msgtype: str) -> str:
    """The .msg text of one type (no dependencies)."""
    return _msg_file(msgtype, ".msg").read_text(encoding="utf-8")


def field_types(msgtype: str) -> list[str]:
    """Complex types one definition refers to, as pkg/msg/Type, in order of first use."""
    pkg = normalize(msgtype).split("/")[0]
    found: list[str] = []
    for raw in definition(msgtype).splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        token = line.split()[0]
        base = re.sub(r"\[.*\]$", "", token).split("<=")[0]
        if base in PRIMITIVES:
            continue
        if base == "Header":
            full = "std_msgs/msg/Header"
        elif "/" in base:
            full = normalize(base)
        else:
            full = f"{pkg}/msg/{base}"
        if full not in found:
            found.append(full)
    return found


def dependencies(msgtype: str) -> list[str]:
    """All types `msgtype` depends on, transitively, depth-first, each once."""
    order: list[str] = []

    def visit(t: str) -> None:
        for dep in field_types(t):
            if dep not in order:
                order.append(dep)
                visit(dep)

    visit(normalize(msgtype))
    return order


@cache
def full_schema(msgtype: str) -> str:
    """The complete ros2msg schema text (type + all dependencies) embedded in an MCAP."""
    parts = [definition(msgtype).rstrip("\n")]
    for dep in dependencies(msgtype):
        parts.append(f"{SEPARATOR}\nMSG: {short(dep)}\n{definition(dep).rstrip(chr(10))}")
    return "\n".join(parts) + "\n"


@cache
def type_hash(msgtype: str) -> str:
    """RIHS01 type description hash (rosidl's .json; rosbags' computation as a fallback)."""
    name = normalize(msgtype)
    try:
        data = json.loads(_msg_file(name, ".json").read_text(encoding="utf-8"))
        for entry in data.get("type_hashes", []):
            if entry.get("type_name") == name:
                return str(entry["hash_string"])
    except (UnknownTypeError, ValueError, KeyError):
        pass
    try:
        return decoding_store([name]).hash_rihs01(name)
    except Exception:  # a missing hash is allowed in rosbag2 metadata
        return ""


def message_class(msgtype: str):
    """The rosidl Python class of a type (needed by rclpy publishers/subscriptions)."""
    pkg, sub, name = normalize(msgtype).split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.{sub}"), name)
    except (ImportError, AttributeError) as exc:
        raise UnknownTypeError(
            f"unknown message type {msgtype!r}: no Python class ({exc})") from None


def split_schema(msgtype: str, schema_text: str) -> dict[str, str]:
    """Inverse of full_schema: {pkg/msg/Type: .msg text} from an embedded ros2msg schema."""
    chunks = re.split(r"^={10,}\s*$", schema_text, flags=re.MULTILINE)
    out = {normalize(msgtype): chunks[0]}
    for chunk in chunks[1:]:
        lines = chunk.strip("\n").split("\n", 1)
        head = lines[0].strip()
        if not head.startswith("MSG:"):
            raise UnknownTypeError(f"schema of {msgtype!r} has a section without 'MSG:' line")
        out[normalize(head[4:].strip())] = lines[1] if len(lines) > 1 else ""
    return out


def decoding_store(msgtypes: list[str] | None = None, schemas: dict[str, str] | None = None):
    """A rosbags Typestore knowing `msgtypes` (from installed .msg) and/or embedded `schemas`."""
    # rosbags only for bags decoded without rclpy (start-up time of the recorder/player nodes)
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.EMPTY)
    types: dict = {}
    for t in msgtypes or []:
        for name in [normalize(t), *dependencies(t)]:
            types.update(get_types_from_msg(definition(name), name))
    for t, text in (schemas or {}).items():
        for name, sub in split_schema(t, text).items():
            types.update(get_types_from_msg(sub, name))
    store.register(types)
    return store
