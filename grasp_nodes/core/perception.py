"""Overhead-image object localisation (thesis §5.4.1) and a perception error model (§6.2).

§5.4.1: "A 2D image is acquired, and the major axis and centroid of the object is determined by
segmenting the object with a binary threshold and fitting an ellipse to this contour." Here:
pixels whose colour differs from the table colour by more than a threshold are foreground, the
largest connected blob is the object, and the ellipse is the blob's equivalent ellipse (same
second moments), computed in world coordinates on the table plane. For a solid ellipse with
semi-axes a >= b the second-moment eigenvalues are a^2/4 and b^2/4, so the reported full axis
lengths are 4*sqrt(eigenvalue); for an L x W rectangle that gives 1.155 L x 1.155 W.

§6.2: perception uncertainty is one of the variation sources that consume a grasp's variation
budget; `PerceptionErrorModel` adds a chosen centroid / axis error to an estimate.

ROS-free: numpy + scipy only.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from grasp_nodes.core.errors import ConfigError, SensorError

DEFAULT_THRESHOLD = 40.0  # colour distance (sum of |dRGB|, 0..765) from the table colour
DEFAULT_MIN_PIXELS = 20  # smaller blobs are noise, not an object

PixelToWorld = Callable[[np.ndarray], np.ndarray]  # [n, 2] (u, v) -> [n, 2] (x, y) m


@dataclass(frozen=True)
class ObjectEstimate:
    """What perception believes about the object (mirrors grasp_interfaces/ObjectEstimate)."""

    centroid_xy: tuple[float, float]  # m, world (table plane)
    major_axis_yaw: float  # rad in (-pi/2, pi/2]; the axis is a line, so yaw and yaw+pi agree
    major_axis_length_m: float  # full length of the equivalent ellipse's major axis
    minor_axis_length_m: float
    area_m2: float = math.nan
    n_pixels: int = 0
    height_m: float = math.nan  # NaN: unknown (§5.4.1 sets the z-height per object)
    touches_border: bool = False  # blob reaches the image edge: likely cut off


def wrap_axis_angle(angle: float) -> float:
    """Map an axis direction to (-pi/2, pi/2] (an axis and its reverse are the same)."""
    return float(-((-angle + math.pi / 2) % math.pi - math.pi / 2))


def table_colour(image: np.ndarray) -> np.ndarray:
    """The background colour: per-channel median of the image border."""
    img = _rgb(image)
    border = np.concatenate([img[0], img[-1], img[:, 0], img[:, -1]]).astype(float)
    return np.median(border, axis=0)


def _rgb(image: np.ndarray) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] < 3 or img.shape[0] < 2 or img.shape[1] < 2:
        raise SensorError(f"expected an RGB image [H, W, 3], got shape {img.shape}")
    return img[:, :, :3]


def segment(image: np.ndarray, table_rgb: np.ndarray | None = None,
            threshold: float = DEFAULT_THRESHOLD) -> np.ndarray:
    """Binary threshold against the table colour (§5.4.1): True where the pixel is not table."""
    if not (math.isfinite(threshold) and threshold > 0):
        raise ConfigError(f"segmentation threshold {threshold} must be positive")
    img = _rgb(image).astype(float)
    ref = table_colour(image) if table_rgb is None else np.asarray(table_rgb, dtype=float)
    if ref.shape != (3,) or not np.all(np.isfinite(ref)):
        raise ConfigError(f"table_rgb must be 3 finite values, got {table_rgb!r}")
    return np.abs(img - ref).sum(axis=2) > threshold


def largest_blob(mask: np.ndarray, min_pixels: int = DEFAULT_MIN_PIXELS) -> np.ndarray:
    """The largest 8-connected foreground blob; SensorError if none has min_pixels."""
    from scipy import ndimage  # ~0.8 s of import: a node that never perceives does not pay it

    labels, n = ndimage.label(np.asarray(mask, dtype=bool), structure=np.ones((3, 3)))
    if n == 0:
        raise SensorError("segmentation found no object: the image is all table")
    sizes = np.bincount(labels.ravel())[1:]
    best = int(np.argmax(sizes))
    if sizes[best] < min_pixels:
        raise SensorError(
            f"segmentation found no object: largest blob has {sizes[best]} px < {min_pixels}")
    return labels == best + 1


def _jacobian(pixel_to_world: PixelToWorld, uv: np.ndarray) -> np.ndarray:
    """d(world xy)/d(pixel uv) at uv, by central differences (exact for the pinhole map)."""
    steps = np.array([[0.5, 0.0], [-0.5, 0.0], [0.0, 0.5], [0.0, -0.5]]) + uv
    w = np.asarray(pixel_to_world(steps), dtype=float)
    return np.stack([w[0] - w[1], w[2] - w[3]], axis=1)


def fit_ellipse(blob: np.ndarray, pixel_to_world: PixelToWorld | None = None,
                ) -> tuple[np.ndarray, float, float, float, float]:
    """Equivalent ellipse of a blob in world units: (centroid, yaw, major, minor, area)."""
    to_world = pixel_to_world if pixel_to_world is not None else (lambda uv: np.asarray(uv))
    vs, us = np.nonzero(blob)
    if us.size == 0:
        raise SensorError("cannot fit an ellipse to an empty blob")
    pts = np.asarray(to_world(np.stack([us, vs], axis=1).astype(float)), dtype=float)
    centroid = pts.mean(axis=0)
    jac = _jacobian(to_world, np.array([us.mean(), vs.mean()]))
    # Each pixel is a small square, not a point: its own spread adds (1/12) J J^T.
    cov = np.cov(pts.T, bias=True) + jac @ jac.T / 12.0
    evals, evecs = np.linalg.eigh(cov)
    major_vec = evecs[:, 1]
    yaw = wrap_axis_angle(math.atan2(major_vec[1], major_vec[0]))
    area = us.size * abs(np.linalg.det(jac))
    return centroid, yaw, 4.0 * math.sqrt(evals[1]), 4.0 * math.sqrt(max(evals[0], 0.0)), area


def estimate_object(image: np.ndarray, pixel_to_world: PixelToWorld | None = None,
                    table_rgb: np.ndarray | None = None, threshold: float = DEFAULT_THRESHOLD,
                    min_pixels: int = DEFAULT_MIN_PIXELS, depth: np.ndarray | None = None,
                    camera_height_m: float | None = None,
                    top_face_tol_m: float | None = None) -> ObjectEstimate:
    """§5.4.1 pipeline: threshold -> largest blob -> ellipse -> centroid + major axis.

    With `depth` (m along a straight-down optical axis) and `camera_height_m`, the object's
    height is the camera height minus the depth of its top (5th percentile of the blob's
    depths); otherwise NaN. `top_face_tol_m` (needs depth) keeps only blob pixels within that
    distance of the top: the side faces a camera sees on a tall object bias the 2D centroid
    towards the camera (an extension; §5.4.1 itself uses the 2D image only).
    """
    blob = largest_blob(segment(image, table_rgb, threshold), min_pixels)
    height = math.nan
    if depth is not None:
        d = np.asarray(depth, dtype=float)
        if d.shape != blob.shape:
            raise SensorError(f"depth shape {d.shape} != image shape {blob.shape}")
        top_depth = float(np.percentile(d[blob], 5))
        if camera_height_m is not None:
            height = float(camera_height_m - top_depth)
        if top_face_tol_m is not None:
            blob = largest_blob(blob & (d <= top_depth + top_face_tol_m), min_pixels)
    elif top_face_tol_m is not None:
        raise SensorError("top_face_tol_m needs a depth image")
    centroid, yaw, major, minor, area = fit_ellipse(blob, pixel_to_world)
    border = bool(blob[0].any() or blob[-1].any() or blob[:, 0].any() or blob[:, -1].any())
    return ObjectEstimate((float(centroid[0]), float(centroid[1])), yaw, major, minor,
                          float(area), int(blob.sum()), height, border)


class PerceptionErrorModel:
    """Adds perception error to an estimate, so perception can spend a variation budget (§6.2).

    Centroid: bias_xy + N(0, centroid_sigma_m^2) per axis; major axis: bias_yaw +
    N(0, axis_sigma_rad^2), wrapped to (-pi/2, pi/2].
    """

    def __init__(self, centroid_sigma_m: float = 0.0, axis_sigma_rad: float = 0.0,
                 bias_xy: tuple[float, float] = (0.0, 0.0), bias_yaw: float = 0.0,
                 rng: np.random.Generator | None = None):
        for name, val in (("centroid_sigma_m", centroid_sigma_m),
                          ("axis_sigma_rad", axis_sigma_rad)):
            if not (math.isfinite(val) and val >= 0):
                raise ConfigError(f"{name}={val} must be >= 0 and finite")
        bias = np.asarray(bias_xy, dtype=float)
        if bias.shape != (2,) or not np.all(np.isfinite(bias)) or not math.isfinite(bias_yaw):
            raise ConfigError(f"bias_xy {bias_xy!r} / bias_yaw {bias_yaw!r} must be finite")
        self.centroid_sigma_m = float(centroid_sigma_m)
        self.axis_sigma_rad = float(axis_sigma_rad)
        self.bias_xy = bias
        self.bias_yaw = float(bias_yaw)
        self.rng = rng if rng is not None else np.random.default_rng(0)

    def apply(self, estimate: ObjectEstimate) -> ObjectEstimate:
        """A new estimate with one draw of the error added."""
        dxy = self.bias_xy + self.centroid_sigma_m * self.rng.standard_normal(2)
        dyaw = self.bias_yaw + self.axis_sigma_rad * self.rng.standard_normal()
        cx, cy = estimate.centroid_xy
        return replace(estimate, centroid_xy=(float(cx + dxy[0]), float(cy + dxy[1])),
                       major_axis_yaw=wrap_axis_angle(estimate.major_axis_yaw + dyaw))
