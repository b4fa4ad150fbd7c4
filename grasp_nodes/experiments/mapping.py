"""`grasp map`: explore an unknown object with the compliant test finger and map it (§4.3).

In-process: a SimWorld scene with the §4.3.4 two-link compliant finger ("test_finger") on the
planar arm and the object (any spec: primitive, compound, OBJ/STL mesh) on its fixed mount;
the exploration is centred on the object's bounding box and sized by its xy radius, both from
its true surface (`sim_bridge.object_geometry`) and the scene spec. The `exploration_stroke`
skill runs through the skill runner and the `SpaceSweeper` is updated on every tick with the
finger pose computed from the hand's own state (measured palm pose + joint encoder,
`finger_state`) and the detector's contact onsets. Nothing the map sees comes from ground truth.

Outputs in `out_dir`:
- contacts.csv: `x,y,z,size`, one row per CONTACT node (centre, edge length; m) in the object
  frame (docs/design.md "Frames"). The world→object transform uses the scene spec (where the
  user put the object), never the simulated object pose.
- map.npz: the whole tree (`map_io.load_map`).
- metrics.json: node counts per state, memory, error against ground truth (`contact_error`
  with trimesh's signed distance to the object's true surface, computed only for this
  report; "unavailable" with the reason when the surface is not closed) and run info.
- map.png.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from grasp_nodes.core.errors import MapError, SpecError
from grasp_nodes.core.skills.base import SkillRequest
from grasp_nodes.core.skills.exploration_stroke import ExplorationStroke, make_detector
from grasp_nodes.core.skills.runner import run_skill
from grasp_nodes.core.space_sweeper import SpaceSweeper
from grasp_nodes.core.space_sweeper.finger_state import finger_pose_from_batch, kinematics_for
from grasp_nodes.core.space_sweeper.map_io import export_contacts_csv, plot_map, save_map
from grasp_nodes.core.space_sweeper.metrics import contact_error, state_counts

HAND = "test_finger"
CONTACT_EXTENT_THRESHOLD_M = 0.040  # §4.3.4: contact sets thresholded at a span of 40 mm
MIN_FINGER_Z_M = 0.009  # finger centre above the table: half the 15 mm link + 1.5 mm


@dataclass(frozen=True)
class Placement:
    """Where the object is, from the scene spec and its true surface (never the simulation)."""

    origin: np.ndarray  # object frame origin in the world (where the spec put it)
    yaw: float
    target: np.ndarray  # world centre of the object's bounding box: the exploration target
    radius: float  # farthest surface point from `target` in the xy plane
    top: float  # world z of the highest surface point


def object_placement(spec) -> Placement:
    """Placement of a parsed ObjectSpec of any shape (primitive, compound, mesh): the extent
    comes from the object's actual geometry (`sim_bridge.object_geometry.footprint`)."""
    from sim_bridge.object_geometry import footprint  # the simulator only where a trial runs

    x, y, z, yaw = spec.pose
    fp = footprint(spec)
    low, high = fp.bounds[:, 2]
    origin = np.array([x, y, -low if z is None else float(z)])  # z None: resting on the table
    c, s = math.cos(yaw), math.sin(yaw)
    cx, cy, cz = fp.centre
    target = origin + np.array([c * cx - s * cy, s * cx + c * cy, cz])
    return Placement(origin, float(yaw), target, fp.radius_xy, float(origin[2] + high))


def world_to_object(centre: np.ndarray, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    T = np.eye(4)
    T[:3, :3] = rot.T
    T[:3, 3] = -rot.T @ centre
    return T


def truth_sdf(spec, T_wo: np.ndarray, dims: int, z_world: float) -> Callable:
    """Ground-truth signed distance in the map frame (metrics only, never fed to the map):
    trimesh's signed distance to the object's true surface (`object_geometry`)."""
    from sim_bridge.object_geometry import SignedDistance  # the simulator only where a trial runs

    to_object = SignedDistance(spec)

    def sdf(p):
        p = np.atleast_2d(np.asarray(p, float))
        if dims == 2:
            p = np.column_stack([p, np.full(len(p), z_world)])
        return to_object(p @ T_wo[:3, :3].T + T_wo[:3, 3])

    return sdf


def explore(object_spec: str, dims: int = 2, resolution: float = 0.001, seed: int = 0,
            out_dir: str | Path = "map_out", params: dict | None = None,
            extent_m: float | None = None, probe: Callable | None = None) -> dict:
    """Run one exploration and write the outputs (module doc); returns the metrics dict.

    `probe(world, batch)` is called every tick (tests/judges only: it may read ground truth,
    nothing it does reaches the map)."""
    from sim_bridge.objects import parse_object_spec  # the simulator only where a trial runs
    from sim_bridge.sim_port import SimHandPort  # the simulator only where a trial runs
    from sim_bridge.world import SimConfig, SimWorld  # the simulator only where a trial runs

    if dims not in (2, 3):
        raise MapError(f"--dims must be 2 or 3, got {dims!r}")
    if not (isinstance(resolution, (int, float)) and math.isfinite(resolution)
            and resolution > 0):
        raise MapError(f"--resolution must be a positive number of metres, got {resolution!r}")
    spec = parse_object_spec(object_spec)
    place = object_placement(spec)
    centre, top = place.target, place.top
    z = max(centre[2], MIN_FINGER_Z_M)
    extent = float(extent_m) if extent_m is not None else 1.25 * place.radius + 0.01
    prm = dict(extent_m=extent, **(params or {}))
    if dims == 3:
        layers = int(prm.get("n_layers", 3))
        spacing = float(prm.get("layer_spacing_m", 0.012))
        prm.setdefault("n_layers", layers)
        prm.setdefault("layer_spacing_m", spacing)
        prm.setdefault("axis_slide_m", 0.004)
        half_z = 0.5 * (layers - 1) * spacing + 0.0075 + 0.005
        if z - half_z < 0.0 or z + half_z > top + 0.0075:
            raise SpecError(f"object too low for {layers} layers {spacing} m apart")
    half = extent + 0.01
    vmin = [centre[0] - half, centre[1] - half] + ([z - half_z] if dims == 3 else [])
    vmax = [centre[0] + half, centre[1] + half] + ([z + half_z] if dims == 3 else [])
    sweeper = SpaceSweeper(dims, vmin, vmax, resolution, CONTACT_EXTENT_THRESHOLD_M)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    world = SimWorld(SimConfig.from_yaml())
    t_wall = time.perf_counter()
    try:
        world.load_scene(HAND, object_spec, "fixed", seed=seed)
        port = SimHandPort(world)
        hand = port.hand
        kin = kinematics_for(hand)
        detector = make_detector(hand)
        skill = ExplorationStroke(prm)
        state = {"q": None, "onsets": 0, "updates": 0}

        def on_tick(batch, contacts, cmd) -> None:
            pose, state["q"] = finger_pose_from_batch(batch, kin, dims, state["q"])
            st = contacts.links.get(kin.distal) if contacts is not None else None
            onset = st is not None and st.in_contact and st.event == "onset"
            state["onsets"] += int(onset)
            sweeper.update(pose, {kin.distal: True} if onset else False)
            state["updates"] += 1
            if probe is not None:
                probe(world, batch)

        request = SkillRequest(target=(float(centre[0]), float(centre[1]), float(z), 0.0))
        result = run_skill(skill, port, detector, request, on_tick=on_tick)
        sim_s = world.now
    finally:
        world.close()
    wall_s = time.perf_counter() - t_wall
    closed = sweeper.finalize()

    T_wo = world_to_object(place.origin, place.yaw)
    T_csv = T_wo.copy()
    if dims == 2:  # 2D map lies in the plane of the finger: z = finger height
        T_csv[:3, 3] += T_wo[:3, 2] * z
    n_rows = export_contacts_csv(sweeper, out / "contacts.csv", T_csv)
    save_map(sweeper, out / "map.npz")
    plot_map(sweeper, out / "map.png", f"{spec.name} ({dims}D), {sweeper.n_nodes()} nodes")
    try:
        err = contact_error(sweeper, truth_sdf(spec, T_wo, dims, z))
        error = {"n_contact_nodes": err.n_nodes, "max_m": _f(err.max_m),
                 "mean_m": _f(err.mean_m), "rms_m": _f(err.rms_m),
                 "max_depth_inside_m": _f(err.max_depth_inside_m)}
    except SpecError as exc:
        error = {"unavailable": str(exc)}
    sets = sweeper.contact_sets()
    metrics = {
        "object": object_spec, "dims": dims, "resolution_m": resolution, "seed": seed,
        "hand": HAND, "finger_height_m": z, "object_centre_world": place.origin.tolist(),
        "object_yaw": place.yaw, "exploration_centre_world": centre.tolist(),
        "exploration_extent_m": extent, "volume_min": list(map(float, vmin)),
        "volume_max": list(map(float, vmax)),
        "counts": state_counts(sweeper), "memory_bytes": sweeper.memory_bytes(),
        "contact_rows": n_rows, "error": error,
        "contact_sets": {s: sum(c.status == s for c in sets)
                         for s in ("open", "location", "bounding", "refuted")},
        "closed_by_finalize": len(closed),
        "run": {"skill": result.as_dict(), "ticks": state["updates"],
                "contact_onsets": state["onsets"], "sim_time_s": sim_s,
                "wall_time_s": wall_s, "params": prm},
    }
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2, default=_json))
    return metrics


def _f(v: float) -> float | None:
    return float(v) if v is not None and math.isfinite(v) else None


def _json(v):
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    return str(v)
