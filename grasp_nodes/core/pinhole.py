"""Pinhole model of the overhead camera (the Kinect of thesis §5.4.1, looking straight down).

The maths perception needs to turn pixels into table coordinates and back, with no renderer:
the simulation (`sim_bridge.sensors.camera`) renders with these intrinsics, the skill executor
reads them back from CameraInfo and localises the object with `grasp_nodes.core.perception`.

Image convention: row v grows towards world -y, column u grows towards world +x (the camera's
"up" is world +y); pixel (u, v) = integer indices, the centre of the pixel. Square pixels:
f_px = (height_px / 2) / tan(fov / 2) (the fov is the vertical one, as pybullet's).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from grasp_nodes.core.errors import ConfigError

NEAR_M = 0.05
FAR_M = 5.0
# The camera's optical frame (REP 103: z along the view, x = image right, y = image down) in
# the world when it looks straight down with the image convention above: the world turned by
# pi about x. Its pose travels on /tf_static (frame "overhead_camera").
STRAIGHT_DOWN_ROTATION = ((1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, -1.0))
STRAIGHT_DOWN_TOL = 1e-3  # rad-ish: entries of the rotation matrix


def _finite_positive(name: str, value: float) -> float:
    if not (math.isfinite(value) and value > 0):
        raise ConfigError(f"camera {name}={value} must be positive and finite")
    return float(value)


def overhead_intrinsics(center_xy: tuple[float, float], height_m: float, width_px: int,
                        height_px: int, fov_deg: float, near_m: float = NEAR_M,
                        far_m: float = FAR_M) -> dict:
    """Pinhole description of a straight-down camera at (x, y, height_m) over the table."""
    _finite_positive("height_m", height_m)
    _finite_positive("fov_deg", fov_deg)
    if not (0 < fov_deg < 170) or width_px < 2 or height_px < 2:
        raise ConfigError(f"camera fov {fov_deg} deg / size {width_px}x{height_px} out of range")
    if not (0 < near_m < height_m < far_m):
        raise ConfigError(f"camera needs near {near_m} < height {height_m} < far {far_m}")
    cx, cy = (float(c) for c in center_xy)
    if not (math.isfinite(cx) and math.isfinite(cy)):
        raise ConfigError(f"camera center {center_xy} must be finite")
    f_px = (height_px / 2.0) / math.tan(math.radians(fov_deg) / 2.0)
    return {
        "width": int(width_px), "height": int(height_px), "fov_deg": float(fov_deg),
        # TinyRenderer samples each pixel at its corner (not its centre) in a bottom-up buffer
        # that pybullet then flips: the optical axis lands on (W/2, H/2 - 1). Measured in
        # test_perception (rendered square at the image centre).
        "fx": f_px, "fy": f_px, "cx": width_px / 2.0, "cy": height_px / 2.0 - 1.0,
        "camera_xyz": (cx, cy, float(height_m)), "near": near_m, "far": far_m,
        "m_per_px_table": float(height_m) / f_px,  # metres per pixel on the table (z = 0)
    }


def straight_down_camera_xyz(pose: np.ndarray) -> tuple[float, float, float]:
    """World position of a camera whose optical-frame pose (4x4, in the world) is ``pose``;
    ConfigError unless it looks straight down as this model assumes (STRAIGHT_DOWN_ROTATION)."""
    pose = np.asarray(pose, dtype=float)
    if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
        raise ConfigError(f"camera pose must be a finite 4x4 transform, got {pose!r}")
    turn = np.abs(pose[:3, :3] - np.asarray(STRAIGHT_DOWN_ROTATION)).max()
    if turn > STRAIGHT_DOWN_TOL:
        raise ConfigError("the overhead camera model needs a straight-down camera (optical "
                          f"frame = world turned by pi about x); its rotation is off by {turn:.3g}")
    x, y, z = (float(v) for v in pose[:3, 3])
    return (x, y, z)


def pixel_to_world(uv: np.ndarray, intrinsics: dict, plane_z: float = 0.0) -> np.ndarray:
    """[n, 2] pixel (u, v) -> [n, 2] world (x, y) on the horizontal plane z = plane_z."""
    uv = np.atleast_2d(np.asarray(uv, dtype=float))
    cam_x, cam_y, cam_z = intrinsics["camera_xyz"]
    scale = (cam_z - plane_z) / intrinsics["fx"]
    x = cam_x + (uv[:, 0] - intrinsics["cx"]) * scale
    y = cam_y - (uv[:, 1] - intrinsics["cy"]) * scale
    return np.stack([x, y], axis=1)


def world_to_pixel(xyz: np.ndarray, intrinsics: dict) -> np.ndarray:
    """[n, 3] (or [n, 2] on z = 0) world points -> [n, 2] pixel (u, v), sub-pixel."""
    pts = np.atleast_2d(np.asarray(xyz, dtype=float))
    z = pts[:, 2] if pts.shape[1] > 2 else np.zeros(len(pts))
    cam_x, cam_y, cam_z = intrinsics["camera_xyz"]
    scale = intrinsics["fx"] / (cam_z - z)
    u = intrinsics["cx"] + (pts[:, 0] - cam_x) * scale
    v = intrinsics["cy"] - (pts[:, 1] - cam_y) * scale
    return np.stack([u, v], axis=1)


def make_pixel_to_world(intrinsics: dict,
                        plane_z: float = 0.0) -> Callable[[np.ndarray], np.ndarray]:
    """A callable [n, 2] pixels -> [n, 2] world xy, for `grasp_nodes.core.perception`."""
    return lambda uv: pixel_to_world(uv, intrinsics, plane_z)
