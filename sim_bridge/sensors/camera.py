"""Overhead camera (the Kinect of thesis §5.4.1, looking straight down at the table).

Renders with pybullet's TinyRenderer (CPU, works in DIRECT mode, no display). The pinhole
model (intrinsics, pixel <-> table maths, image convention) is core's:
`grasp_nodes.core.pinhole`, so perception needs no simulator.
"""

from __future__ import annotations

import numpy as np
import pybullet as p

from grasp_nodes.core.pinhole import (  # noqa: F401 - the pinhole maths, re-exported for tools
    FAR_M,
    NEAR_M,
    make_pixel_to_world,
    overhead_intrinsics,
    pixel_to_world,
    world_to_pixel,
)


def render_overhead(client: int, center_xy: tuple[float, float] = (0.0, 0.0),
                    height_m: float = 1.0, width_px: int = 160, height_px: int = 120,
                    fov_deg: float = 43.0, noise_sigma: float = 0.0,
                    rng: np.random.Generator | None = None, near_m: float = NEAR_M,
                    far_m: float = FAR_M) -> tuple[np.ndarray, np.ndarray, dict]:
    """Render (rgb uint8 [H, W, 3], depth float32 [H, W] m along the optical axis, intrinsics).

    Defaults: 43 deg vertical fov (the Kinect's), 1 m above the table. `noise_sigma` adds
    Gaussian pixel noise (grey levels) when > 0.
    """
    intr = overhead_intrinsics(center_xy, height_m, width_px, height_px, fov_deg, near_m, far_m)
    cam = intr["camera_xyz"]
    view = p.computeViewMatrix(cameraEyePosition=cam, cameraTargetPosition=[cam[0], cam[1], 0.0],
                               cameraUpVector=[0, 1, 0], physicsClientId=client)
    proj = p.computeProjectionMatrixFOV(fov=fov_deg, aspect=width_px / height_px,
                                        nearVal=near_m, farVal=far_m, physicsClientId=client)
    _, _, rgba, depth_buf, _ = p.getCameraImage(
        width_px, height_px, viewMatrix=view, projectionMatrix=proj, shadow=0,
        lightDirection=[0.0, 0.0, 1.0], renderer=p.ER_TINY_RENDERER, physicsClientId=client)
    rgb = np.asarray(rgba, dtype=np.uint8).reshape(height_px, width_px, 4)[:, :, :3].copy()
    buf = np.asarray(depth_buf, dtype=np.float64).reshape(height_px, width_px)
    depth = (far_m * near_m / (far_m - (far_m - near_m) * buf)).astype(np.float32)
    if noise_sigma > 0:
        rng = rng if rng is not None else np.random.default_rng(0)
        noisy = rgb.astype(float) + noise_sigma * rng.standard_normal(rgb.shape)
        rgb = np.clip(np.round(noisy), 0, 255).astype(np.uint8)
    intr["view_matrix"] = tuple(view)
    intr["projection_matrix"] = tuple(proj)
    return rgb, depth, intr
