"""Test objects in pybullet: the table, spawning an ObjectSpec, and the §2.4 fixed mount.

Specs (the grammar, the catalog config/objects.yaml, the object frame) are
`sim_bridge.object_spec`; this module re-exports its names (`parse_object_spec`,
`load_object_catalog`, `ObjectSpec`, ...) for its callers.

`spawn_object(client, spec, "free" | "fixed" | "seated", rng)` builds the body; "fixed" holds the
object in a `FixedMount` (§2.4 square peg on a 6-axis F/T sensor); "seated" stands it on the
same sensor plate without the peg (held by weight and friction only: it can be dislodged).
Mesh collision: pybullet turns a mesh into its convex hull for a body with mass. The mounted
object has mass (it stands on the sensor plate) but the peg holds it, so a non-convex mesh on
the fixed mount collides as its triangle mesh (GEOM_FORCE_CONCAVE_TRIMESH: hollows and notches
are real), with the filled solid's inertia (pybullet gives a triangle mesh none); a free mesh
keeps the convex hull, the shape Bullet simulates reliably for a moving body.
"""

from __future__ import annotations

import hashlib
import math
import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pybullet as p

from grasp_nodes.core.errors import SpecError
from grasp_nodes.core.mounts import FT_MOUNTS, MOUNTS, check_mount
from sim_bridge.object_spec import (
    COMMON_KEYS,
    DEFAULT_CATALOG,
    DEFAULT_MASS,
    DEFAULT_MU,
    DEFAULT_RGBA,
    PART_DIMS,
    POSE_KEYS,
    PRIMITIVE_DIMS,
    SHAPES,
    ObjectSpec,
    Part,
    load_object_catalog,
    parse_object_spec,
    positive,
    ring_boxes,
    rpy_matrix,
    stl_triangles,
)
from sim_bridge.sensors.force_torque import ForceTorqueSensorModel

__all__ = [  # with the spec names re-exported from sim_bridge.object_spec
    "COMMON_KEYS",
    "DEFAULT_CATALOG",
    "DEFAULT_MASS",
    "DEFAULT_MU",
    "DEFAULT_RGBA",
    "MOUNTS",
    "MOUNT_PLATE_HALF",
    "MOUNT_PLATE_MASS",
    "PART_DIMS",
    "PEG_DEPTH_M",
    "PEG_MAX_FORCE_N",
    "POSE_KEYS",
    "PRIMITIVE_DIMS",
    "ROLLING_RESISTANCE_M",
    "SHAPES",
    "TABLE_HALF_EXTENTS",
    "TABLE_MU",
    "TABLE_RGBA",
    "FixedMount",
    "ObjectSpec",
    "Part",
    "SimObject",
    "forget_table",
    "load_object_catalog",
    "make_table",
    "parse_object_spec",
    "spawn_object",
]

TABLE_HALF_EXTENTS = (0.75, 0.75, 0.02)  # m; top face at z = 0 (hand_port convention)
TABLE_RGBA = (0.30, 0.45, 0.30, 1.0)  # matte green, the background for §5.4.1 segmentation
TABLE_MU = 0.5
# Rolling resistance as a lever arm b (m): a rolling object feels a torque b * N. Real contacts
# of hard plastic, wood or metal on a table have b of a few hundredths of a millimetre (rolling
# resistance coefficient b / r ~ 0.001-0.005 for r = 10-50 mm; assumed, no thesis figure).
# Without it, Bullet's box-cylinder contact lets a rod lying at a yaw off the table's axes roll
# away on its own (measured: 36 mm in 3 s from rest, session 6, docs/parameters.md).
ROLLING_RESISTANCE_M = 5e-5


# ----------------------------------------------------------------------------- meshes


def _obj_for_pybullet(path: str) -> str:
    """pybullet reads .obj; an .stl is converted to a cached .obj first."""
    if Path(path).suffix.lower() == ".obj":
        return path
    tris = stl_triangles(Path(path))
    digest = hashlib.sha1(Path(path).read_bytes()).hexdigest()[:16]
    out = Path(tempfile.gettempdir()) / f"grasp_nodes_stl_{digest}.obj"
    if not out.exists():
        lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in tris.reshape(-1, 3)]
        lines += [f"f {3 * i + 1} {3 * i + 2} {3 * i + 3}" for i in range(len(tris))]
        tmp = out.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text("\n".join(lines) + "\n")
        tmp.replace(out)
    return str(out)


# ----------------------------------------------------------------------------- spawning


def _collision_and_visual(client: int, spec: ObjectSpec,
                          concave: bool = False) -> tuple[int, int]:
    kw = {"physicsClientId": client}
    if spec.shape == "mesh":
        file = _obj_for_pybullet(spec.mesh_path)
        scale = [spec.mesh_scale] * 3
        flags = p.GEOM_FORCE_CONCAVE_TRIMESH if concave else 0
        col = p.createCollisionShape(p.GEOM_MESH, fileName=file, meshScale=scale, flags=flags,
                                     **kw)
        vis = p.createVisualShape(p.GEOM_MESH, fileName=file, meshScale=scale,
                                  rgbaColor=spec.rgba, **kw)
        if col < 0 or vis < 0:
            raise SpecError(f"pybullet could not load mesh {spec.mesh_path}")
        return col, vis
    boxes: list[tuple[int, dict]] = []  # (geom type, kwargs incl. frame)
    for part in spec.parts or (Part(spec.shape, spec.dims),):
        d = dict(part.dims)
        quat = list(p.getQuaternionFromEuler(part.rpy))
        if part.shape == "ring":
            for half, pos, q in ring_boxes(part):
                boxes.append((p.GEOM_BOX, {"halfExtents": half, "pos": pos, "quat": q}))
        elif part.shape == "box":
            half = [d["x"] / 2, d["y"] / 2, d["z"] / 2]
            boxes.append((p.GEOM_BOX, {"halfExtents": half, "pos": list(part.pos), "quat": quat}))
        elif part.shape == "cylinder":
            boxes.append((p.GEOM_CYLINDER, {"radius": d["r"], "length": d["h"],
                                            "pos": list(part.pos), "quat": quat}))
        else:
            boxes.append((p.GEOM_SPHERE, {"radius": d["r"], "pos": list(part.pos),
                                          "quat": quat}))
    if len(boxes) == 1 and not spec.parts:
        geom, a = boxes[0]
        shape_kw = {k: v for k, v in a.items() if k not in ("pos", "quat")}
        # pybullet names a cylinder's length "height" for collision, "length" for visuals
        col_kw = {("height" if k == "length" else k): v for k, v in shape_kw.items()}
        col = p.createCollisionShape(geom, **col_kw, **kw)
        vis = p.createVisualShape(geom, rgbaColor=spec.rgba, **shape_kw, **kw)
        return col, vis
    col = p.createCollisionShapeArray(
        shapeTypes=[g for g, _ in boxes],
        halfExtents=[a.get("halfExtents", [0, 0, 0]) for _, a in boxes],
        radii=[a.get("radius", 0.0) for _, a in boxes],
        lengths=[a.get("length", 0.0) for _, a in boxes],
        collisionFramePositions=[a["pos"] for _, a in boxes],
        collisionFrameOrientations=[a["quat"] for _, a in boxes],
        **kw,
    )
    vis = p.createVisualShapeArray(
        shapeTypes=[g for g, _ in boxes],
        halfExtents=[a.get("halfExtents", [0, 0, 0]) for _, a in boxes],
        radii=[a.get("radius", 0.0) for _, a in boxes],
        lengths=[a.get("length", 0.0) for _, a in boxes],
        rgbaColors=[list(spec.rgba)] * len(boxes),
        visualFramePositions=[a["pos"] for _, a in boxes],
        visualFrameOrientations=[a["quat"] for _, a in boxes],
        **kw,
    )
    return col, vis


_TABLES: dict[int, int] = {}


def forget_table(client: int) -> None:
    """Drop the cached table of ``client`` (call after resetSimulation: its body is gone)."""
    _TABLES.pop(client, None)


def make_table(client: int) -> int:
    """The table (a static box, top face at z = 0); created once per client, returns its id."""
    kw = {"physicsClientId": client}
    body = _TABLES.get(client)
    alive = {p.getBodyUniqueId(i, **kw) for i in range(p.getNumBodies(**kw))}
    if body is not None and body in alive:  # client ids are reused after a disconnect
        try:
            shape = p.getCollisionShapeData(body, -1, **kw)
            if shape and np.allclose(np.array(shape[0][3]) / 2, TABLE_HALF_EXTENTS):
                return body
        except p.error:
            pass
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=TABLE_HALF_EXTENTS, **kw)
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=TABLE_HALF_EXTENTS, rgbaColor=TABLE_RGBA,
                              **kw)
    body = p.createMultiBody(0.0, col, vis, basePosition=[0, 0, -TABLE_HALF_EXTENTS[2]], **kw)
    p.changeDynamics(body, -1, lateralFriction=TABLE_MU, **kw)
    _TABLES[client] = body
    return body


@dataclass
class SimObject:
    """A spawned object. `pose()` is ground truth: for the trial judge and metrics only."""

    client: int
    spec: ObjectSpec
    body_id: int
    mount: object | None = None  # FixedMount when spawned with mount="fixed"
    _removed: bool = field(default=False, repr=False)

    def pose(self) -> np.ndarray:
        """Ground-truth [x, y, z, roll, pitch, yaw] of the object frame in the world."""
        pos, quat = p.getBasePositionAndOrientation(self.body_id, physicsClientId=self.client)
        return np.array([*pos, *p.getEulerFromQuaternion(quat)])

    def remove(self) -> None:
        if self._removed:
            return
        if self.mount is not None:
            self.mount.remove()
        p.removeBody(self.body_id, physicsClientId=self.client)
        self._removed = True


# object_geometry imports trimesh (~3 s here): imported only when a mesh goes on the fixed mount,
# for start-up time (it imports object_spec, not this module: no cycle)
def _mesh_is_convex(spec: ObjectSpec) -> bool:
    from sim_bridge.object_geometry import is_convex

    return is_convex(spec)


def _solid_inertia(spec: ObjectSpec) -> list[float]:
    from sim_bridge.object_geometry import solid_inertia_diagonal  # it imports this module's spec

    return solid_inertia_diagonal(spec)


def spawn_object(client: int, spec: ObjectSpec, mount: str = "free",
                 rng: np.random.Generator | None = None) -> SimObject:
    """Create `spec` in the world: "free" resting on the table, "fixed" in a FixedMount (the
    §2.4 square peg), or "seated": on the same F/T plate without the peg, held only by its
    weight and friction (§2.4's "unfixed object", which a push can dislodge).

    rng seeds the mount's F/T sensor noise (unused for free objects).
    """
    check_mount(mount)  # the mount names: grasp_nodes.core.mounts
    kw = {"physicsClientId": client}
    table = make_table(client)
    x, y, z, yaw = spec.pose
    if z is None:
        z = -spec.z_extent()[0]  # lowest point on the table top (z = 0)
    # a mesh held by the peg keeps its hollows; a seated one can move: its convex hull
    concave = mount == "fixed" and spec.shape == "mesh" and not _mesh_is_convex(spec)
    col, vis = _collision_and_visual(client, spec, concave)
    body = p.createMultiBody(spec.mass, col, vis, basePosition=[x, y, z],
                             baseOrientation=p.getQuaternionFromEuler((0, 0, yaw)), **kw)
    if concave:  # pybullet gives a triangle mesh no inertia: the filled solid's
        p.changeDynamics(body, -1, localInertiaDiagonal=_solid_inertia(spec), **kw)
    # Bullet combines rolling friction as b_obj * mu_table + b_table * mu_obj; the table has
    # none, so the object's coefficient carries the pair's lever arm
    p.changeDynamics(body, -1, lateralFriction=spec.mu,
                     rollingFriction=ROLLING_RESISTANCE_M / TABLE_MU, **kw)
    obj = SimObject(client, spec, body)
    if mount in FT_MOUNTS:
        obj.mount = FixedMount(client, body, table_id=table, rng=rng,
                               bottom_local_z=spec.z_extent()[0], peg=mount == "fixed")
    return obj


# ----------------------------------------------------------------------------- fixed mount

def _mount_config() -> dict:
    """The `fixed_mount` section of config/sim.yaml (numbers and their sources there)."""
    import yaml  # the mount's numbers only; read once at import

    from grasp_nodes.core.config_files import CONFIG_DIR

    path = CONFIG_DIR / "sim.yaml"
    data = yaml.safe_load(path.read_text()) if path.exists() else {}
    section = dict((data or {}).get("fixed_mount") or {})
    section.pop("source", None)
    known = {"peg_depth_m", "plate_mu", "dislodged_m", "dislodged_rad"}
    if set(section) - known:
        raise SpecError(f"{path}: unknown fixed_mount keys {sorted(set(section) - known)}")
    return {k: positive(k, float(v), "fixed_mount") for k, v in section.items()}


_MOUNT = _mount_config()
PEG_DEPTH_M = _MOUNT.get("peg_depth_m", 0.02)  # config/sim.yaml fixed_mount
MOUNT_PLATE_HALF = (0.04, 0.04, 0.005)  # m, the sensor's tool plate the object stands on
MOUNT_PLATE_MASS = 0.1  # kg; tared out with the object's weight
PEG_MAX_FORCE_N = 1.0e4  # the peg is rigid: far above any grasp force
# Seated (no peg), config/sim.yaml fixed_mount: the plate's friction, and "dislodged" = the
# object's origin moved this far in the plane from its rest pose or tilted this much
PLATE_MU = _MOUNT.get("plate_mu", TABLE_MU)
DISLODGED_M = _MOUNT.get("dislodged_m", 0.002)
DISLODGED_RAD = _MOUNT.get("dislodged_rad", 0.05)


class FixedMount:
    """§2.4 mount: a square peg holds the object's planar position and yaw on a 6-axis F/T
    sensor, yet the object can be lifted straight up and out.

    Physics: the sensor is a fixed-base multibody whose one link (the tool plate) sits on the
    sensor through a fixed joint carrying pybullet's joint force/torque sensor. The object
    stands on the plate (real contact: weight, friction) and is tied to it by a prismatic
    constraint along the vertical (the peg: no planar motion, no rotation). Everything the
    object does to the plate (peg reaction + contact) goes through the sensed joint, as in the
    real sensor. When the object's bottom rises more than `peg_depth_m` the peg is out: the
    constraint is removed and the object is free.

    ``peg=False`` ("seated"): the same plate and sensor without the peg. The object stands on
    the plate held by its weight and the plate friction only, so a planar push beyond what
    friction and its footprint resist (about mu m g sliding, m g b / h tipping: §2.4's "force
    required to overcome friction and displace it") slides or tips it. Once it has moved
    `DISLODGED_M` (or tilted `DISLODGED_RAD`) it is `dislodged()`, and from then on it also
    stands on the table (the collision with the table is turned back on), off the sensor.

    Reading (`read_wrench`): [fx, fy, fz, tx, ty, tz], the load the object puts on the mount
    (push the object towards +x -> fx > 0), in the mount frame (origin at the plate's top
    centre under the object, axes = the object's yaw at spawn, z up), minus the static weight of
    object + plate (tare), through `ForceTorqueSensorModel` (noise, 0.1 N steps, 1 kHz).
    """

    def __init__(self, client: int, object_id: int, table_id: int | None = None,
                 sensor: ForceTorqueSensorModel | None = None,
                 rng: np.random.Generator | None = None, peg_depth_m: float = PEG_DEPTH_M,
                 bottom_local_z: float | None = None, peg: bool = True):
        self.client = client
        self.object_id = object_id
        self.table_id = table_id
        self.peg_depth_m = positive("peg_depth_m", float(peg_depth_m), "FixedMount")
        # the sensor's generator is its own (spawn_object seeds one per mount): it may draw ahead
        self.sensor = (sensor if sensor is not None
                       else ForceTorqueSensorModel(rng=rng, draw_ahead=True))
        kw = {"physicsClientId": client}
        pos, quat = p.getBasePositionAndOrientation(object_id, **kw)
        if bottom_local_z is None:  # fall back to the (slightly padded) AABB
            bottom_local_z = p.getAABB(object_id, -1, **kw)[0][2] - pos[2]
        self._bottom_local = float(bottom_local_z)  # object's bottom in its own frame
        self._rest_bottom_z = pos[2] + self._bottom_local
        yaw = p.getEulerFromQuaternion(quat)[2]
        self.origin = np.array([pos[0], pos[1], self._rest_bottom_z])
        self.yaw = yaw
        self._rot = rpy_matrix((0.0, 0.0, yaw))
        self.body_id = self._build_sensor_body()
        self.peg = bool(peg)
        self._peg: int | None = None
        if self.peg:
            self._peg = p.createConstraint(
                self.body_id, 0, object_id, -1, p.JOINT_PRISMATIC, [0, 0, 1],
                [0, 0, 0], [0, 0, self._bottom_local], **kw)
            p.changeConstraint(self._peg, maxForce=PEG_MAX_FORCE_N, **kw)
        else:
            p.changeDynamics(self.body_id, 0, lateralFriction=PLATE_MU, **kw)
        self._rest_pos = np.array(pos)
        self._rest_quat = quat
        self._dislodged = False
        if table_id is not None:  # the mount stands in a hole in the table
            p.setCollisionFilterPair(object_id, table_id, -1, -1, 0, **kw)
            for link in (-1, 0):
                p.setCollisionFilterPair(self.body_id, table_id, link, -1, 0, **kw)
        self._tare = self._static_load()
        self._lifted = False

    def _build_sensor_body(self) -> int:
        kw = {"physicsClientId": self.client}
        hx, hy, hz = MOUNT_PLATE_HALF
        base_col = p.createCollisionShape(p.GEOM_BOX, halfExtents=[hx, hy, 0.02], **kw)
        # The plate's link frame is its top face centre: the sensor's reporting origin.
        plate_col = p.createCollisionShape(p.GEOM_BOX, halfExtents=[hx, hy, hz],
                                           collisionFramePosition=[0, 0, -hz], **kw)
        quat = p.getQuaternionFromEuler((0, 0, self.yaw))
        body = p.createMultiBody(
            0.0, base_col, -1, basePosition=(self.origin - [0, 0, 2 * hz + 0.02]).tolist(),
            baseOrientation=quat, linkMasses=[MOUNT_PLATE_MASS],
            linkCollisionShapeIndices=[plate_col],
            linkVisualShapeIndices=[-1],  # flush with the table top: the camera sees the table
            linkPositions=[[0, 0, 2 * hz + 0.02]], linkOrientations=[[0, 0, 0, 1]],
            linkInertialFramePositions=[[0, 0, -hz]],
            linkInertialFrameOrientations=[[0, 0, 0, 1]], linkParentIndices=[0],
            linkJointTypes=[p.JOINT_FIXED], linkJointAxis=[[0, 0, 1]], **kw)
        p.enableJointForceTorqueSensor(body, 0, True, **kw)
        return body

    def _gravity(self) -> np.ndarray:
        par = p.getPhysicsEngineParameters(physicsClientId=self.client)
        keys = ("gravityAccelerationX", "gravityAccelerationY", "gravityAccelerationZ")
        return np.array([par.get(k, 0.0) for k in keys])

    def _static_load(self) -> np.ndarray:
        """Load of the resting object + plate on the sensor, mount frame (the tare)."""
        kw = {"physicsClientId": self.client}
        g = self._gravity()
        m_obj = p.getDynamicsInfo(self.object_id, -1, **kw)[0]
        com = np.array(p.getBasePositionAndOrientation(self.object_id, **kw)[0])
        force = (m_obj + MOUNT_PLATE_MASS) * g  # plate COM is under the origin: no torque
        torque = np.cross(com - self.origin, m_obj * g)
        return np.concatenate([self._rot.T @ force, self._rot.T @ torque])

    def true_wrench(self) -> np.ndarray:
        """Noise-free, tared load on the sensor in the mount frame (ground truth)."""
        return self.wrenches_from_reactions([self.reaction()])[0]

    def reaction(self) -> tuple[float, ...]:
        """pybullet's raw reaction (6 numbers) on the plate's joint, this step: the cheap read
        a 1 kHz loop stores, turned into wrenches later by `wrenches_from_reactions`."""
        # the client id positionally: pybullet's keyword parsing is ~0.4 µs of this ~2 µs
        # call, made on every physics step (#17)
        return p.getJointState(self.body_id, 0, self.client)[2]

    def wrenches_from_reactions(self, reactions) -> np.ndarray:
        """True wrenches (n, 6) of n `reaction` reads, each as `true_wrench` at its step."""
        # pybullet reports the reaction on the plate's joint in the joint frame; the load the
        # plate puts on the sensor is its negative.
        return -np.asarray(reactions, dtype=float).reshape(-1, 6) - self._tare

    def update(self) -> None:
        """Release the peg once the object is lifted past it; a seated object that has been
        pushed off its rest pose is dislodged (call after each physics step)."""
        if self._lifted:
            return
        # Runs on every physics step (1 kHz) until the object is out: no keyword dict, the
        # client id passed positionally (pybullet's keyword parsing is ~0.4-0.9 µs of a ~2 µs
        # pose read), the release and dislodge work out of line (#17). The pose is still read
        # on every step: the release changes the physics, so it must happen on the same step.
        pos, quat = p.getBasePositionAndOrientation(self.object_id, self.client)
        if pos[2] + self._bottom_local - self._rest_bottom_z > self.peg_depth_m:
            self._release()
        elif not self.peg and not self._dislodged:
            self._check_dislodged(pos, quat)

    def step_hook(self) -> Callable[[bool], tuple[float, ...] | None]:
        """The mount's work after a physics step in one call: ``hook(read)`` = `update` and,
        when ``read``, `reaction` (returned), with the plate and client ids bound once (the
        world makes a hook per control tick and calls it on each of its 1 kHz steps, #17)."""
        update, joint_state = self.update, p.getJointState
        plate, client = self.body_id, self.client

        def hook(read: bool) -> tuple[float, ...] | None:
            update()
            return joint_state(plate, 0, client)[2] if read else None  # = reaction()

        return hook

    def _release(self) -> None:
        """The object's bottom rose past the peg: the peg is out, the object is free."""
        if self._peg is not None:
            p.removeConstraint(self._peg, physicsClientId=self.client)
            self._peg = None
        self._table_collision_on()
        self._lifted = True

    def _check_dislodged(self, pos, quat) -> None:
        """Seated mount: moved or tilted past the thresholds -> dislodged, onto the table."""
        moved = math.hypot(pos[0] - self._rest_pos[0], pos[1] - self._rest_pos[1])
        tilt = p.getDifferenceQuaternion(self._rest_quat, quat, self.client)
        angle = 2.0 * math.acos(min(1.0, abs(tilt[3])))
        if moved > DISLODGED_M or angle > DISLODGED_RAD:
            self._dislodged = True
            self._table_collision_on()

    def _table_collision_on(self) -> None:
        if self.table_id is not None:
            p.setCollisionFilterPair(self.object_id, self.table_id, -1, -1, 1,
                                     physicsClientId=self.client)

    def dislodged(self) -> bool:
        """A seated object pushed off its rest pose (never for the peg: it holds)."""
        self.update()
        return self._dislodged

    def read_wrench(self) -> np.ndarray:
        """One 1 kHz F/T sample (6,) [fx, fy, fz, tx, ty, tz] N, N*m, mount frame, tared."""
        self.update()
        return self.sensor.measure(self.true_wrench())

    def lifted_out(self) -> bool:
        self.update()
        return self._lifted

    def remove(self) -> None:
        kw = {"physicsClientId": self.client}
        if self._peg is not None:
            p.removeConstraint(self._peg, **kw)
            self._peg = None
        self._lifted = True
        p.removeBody(self.body_id, **kw)
