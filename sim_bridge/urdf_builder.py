"""URDF text to a file pybullet can load; the URDF itself comes from `grasp_nodes.core.urdf`.

The XML elements and solid inertias moved to `grasp_nodes.core.urdf_xml` (the ROS graph
publishes the same robot without the simulator); they are re-exported here for the
simulation's tests.
"""

from __future__ import annotations

import os
import tempfile

from grasp_nodes.core.urdf_xml import (  # noqa: F401 - re-exported (see the docstring)
    Shape,
    box_inertia,
    capsule_inertia,
    cylinder_inertia,
    joint_xml,
    link_xml,
    robot_xml,
)


def write_temp_urdf(text: str, prefix: str = "grasp_") -> str:
    """Write URDF text to a temp file and return its path (caller deletes it after loading)."""
    # One tag per line: pybullet's URDF loader fails on very long lines ("Cannot find child
    # link for joint ..." with a ~20 kB single-line file).
    text = text.replace("><", ">\n<")
    fd, path = tempfile.mkstemp(prefix=prefix, suffix=".urdf")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    return path
