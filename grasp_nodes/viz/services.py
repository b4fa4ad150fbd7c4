"""ROS services offered to Foxglove viewers ("call service"), CDR in and out.

Foxglove's service protocol carries a request and a response schema per service; for a ROS
service these are the two halves of its .srv file as `ros2msg` text, each followed by the
definitions of the message types it uses (the rosbag2/MCAP convention of
bag.typestore.full_schema, whose dependency walk and section format are reused here). The
request payload is the CDR the viewer serialized from that schema; the response goes back as
the ROS service's CDR.
"""

from __future__ import annotations

import re
from pathlib import Path

from grasp_nodes.bag import typestore
from grasp_nodes.bag.errors import UnknownTypeError

_SRV_RE = re.compile(r"^([A-Za-z0-9_]+)/(?:srv/)?([A-Za-z0-9_]+)$")


def srv_file(srvtype: str) -> Path:
    m = _SRV_RE.match(srvtype.strip())
    if not m:
        raise UnknownTypeError(f"malformed service type {srvtype!r} (want pkg/srv/Type)")
    for share in typestore.share_dirs():
        path = share / m.group(1) / "srv" / f"{m.group(2)}.srv"
        if path.is_file():
            return path
    raise UnknownTypeError(f"unknown service type {srvtype!r}: no .srv file found")


def _part_types(pkg: str, text: str) -> list[str]:
    """The message types one half of a .srv names, as pkg/msg/Type (the rule of
    typestore.field_types, for text that is not an installed .msg)."""
    found: list[str] = []
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        base = re.sub(r"\[.*\]$", "", line.split()[0]).split("<=")[0]
        if base in typestore.PRIMITIVES:
            continue
        full = ("std_msgs/msg/Header" if base == "Header" else
                typestore.normalize(base) if "/" in base else f"{pkg}/msg/{base}")
        if full not in found:
            found.append(full)
    return found


def srv_schemas(srvtype: str) -> tuple[str, str]:
    """(request, response) ros2msg schema texts of a service type."""
    pkg = srvtype.split("/")[0]
    text = srv_file(srvtype).read_text(encoding="utf-8")
    halves = re.split(r"^---\s*$", text, maxsplit=1, flags=re.MULTILINE)
    if len(halves) != 2:
        raise UnknownTypeError(f"{srvtype}: .srv without a '---' line")
    out = []
    for half in halves:
        deps: list[str] = []
        for t in _part_types(pkg, half):
            for d in [t, *typestore.dependencies(t)]:
                if d not in deps:
                    deps.append(d)
        parts = [half.strip("\n")]
        parts += [f"{typestore.SEPARATOR}\nMSG: {typestore.short(d)}\n"
                  f"{typestore.definition(d).rstrip(chr(10))}" for d in deps]
        out.append("\n".join(parts) + "\n")
    return out[0], out[1]
