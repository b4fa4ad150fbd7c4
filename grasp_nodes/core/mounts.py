"""Where a scene's object stands: the mount names (thesis §2.4, §5.4).

The one list of mounts. The simulator (sim_bridge.objects.spawn_object, SimWorld.load_scene,
the sim_bridge node's `mount` parameter and /sim/load_scene service) and the tools (trial,
sweep, the CLIs' --mount) all read it here, in core, so the tools can check a mount without
importing the simulator (pybullet) first.

* ``free``: loose on the table (ch. 5/6: §5.4.2-5.4.3's grasps of objects on the table).
* ``fixed``: the §2.4 F/T mount: the object "mounted to the force sensor mount via a square
  peg, such that position and orientation in the plane were fixed, yet the object could be
  lifted up out of the mount after grasping". The ch. 2 protocol (and §5.4.4's cylinder).
* ``seated``: the same F/T plate without the peg: held by its weight and the plate friction
  only, so a push that beats friction or tips it dislodges it (§2.4's "unfixed object", §2.6:
  "the robot tries to push the hand through the object, dislodging it from its rest
  position"). No preset uses it: the thesis measured on the peg.
"""

from __future__ import annotations

from grasp_nodes.core.errors import SpecError

MOUNTS: tuple[str, ...] = ("free", "fixed", "seated")

# one line each, for --help texts and parameter descriptions
MOUNT_HELP: dict[str, str] = {
    "free": "loose on the table",
    "fixed": "on the F/T mount, held in the plane by the square peg (§2.4), liftable",
    "seated": "on the F/T plate without the peg (weight and friction only: can be dislodged)",
}

# the mounts that stand the object on the F/T sensor (they publish /mount/wrench)
FT_MOUNTS: tuple[str, ...] = ("fixed", "seated")


def check_mount(mount: str) -> str:
    """`mount` if it names a mount, else SpecError naming the mounts."""
    if mount not in MOUNTS:
        raise SpecError(f"unknown mount {mount!r}; mounts: {', '.join(MOUNTS)}")
    return mount


def mounts_help() -> str:
    """'free (loose on the table) | fixed (...) | seated (...)'."""
    return " | ".join(f"{m} ({MOUNT_HELP[m]})" for m in MOUNTS)
