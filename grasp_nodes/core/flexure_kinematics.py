"""Kinematics of a multi-DOF flexure joint from rotation rates along its axis (thesis §3.3.1).

Joint frame (shared by the sensor models and the calibrations): origin at the centre of the
proximal end face of the flexure, +z along the joint from the proximal to the distal link,
+x the flexion axis (softest), +y the lateral axis (in-plane bending of the wide flexure, the
stiff axis the thesis drops, §3.3.1 / Fig. 3.5), so rotation about +z is twist.
Angles are reported as intrinsic X-Y-Z Euler angles ``(θx, θy, θz)`` = (flexion, lateral,
twist): ``R = Rx(θx) @ Ry(θy) @ Rz(θz)``.

Axis names versus the thesis: §3.2/§3.3 call the twist axis "y" and the stiff in-plane axis
"z"; this project (FlexureJointEstimate.msg) uses x flexion, y lateral, z twist. The physics is
the same; only the labels differ (thesis θy ↔ our θz, thesis θz ↔ our θy).

Deformation (the input of eq. 3.1-3.2): ``d = [kx_p, kz_p, kx_d, kz_d]`` — the local rotation
rate about x (flexion) and z (twist) at the proximal (p) and distal (d) end of the joint,
expressed as "rate x joint length" (rad): a joint under a pure moment has a uniform rate and
then kx_p = kx_d = its total flexion angle, exactly as the thesis calibrates them against the
tracker under pure moments (§3.3.3). Rates are linearly interpolated along the joint (Fig. 3.6).
"""

from __future__ import annotations

import numpy as np

from grasp_nodes.core.errors import ConfigError

_EYE3 = np.eye(3)
_EYE3.flags.writeable = False  # shared constant: I + ... always makes a new array
N_STEPS_THESIS = 5  # §3.3.3: "five steps along the length of the joint"
SCHEMES = ("midpoint", "eq32")


def _rot(axis: int, angle: np.ndarray) -> np.ndarray:
    angle = np.asarray(angle, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros((*angle.shape, 3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    out[..., axis, axis] = 1.0
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., i, j] = -s
    out[..., j, i] = s
    return out


def rot_x(angle: np.ndarray | float) -> np.ndarray:
    """Rotation(s) about x, shape (..., 3, 3)."""
    return _rot(0, angle)


def rot_y(angle: np.ndarray | float) -> np.ndarray:
    return _rot(1, angle)


def rot_z(angle: np.ndarray | float) -> np.ndarray:
    return _rot(2, angle)


def euler_xyz_to_matrix(theta_xyz: np.ndarray) -> np.ndarray:
    """(..., 3) intrinsic X-Y-Z Euler angles -> (..., 3, 3) rotation matrices."""
    t = np.asarray(theta_xyz, dtype=float)
    return rot_x(t[..., 0]) @ rot_y(t[..., 1]) @ rot_z(t[..., 2])


def matrix_to_euler_xyz(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices -> (..., 3) intrinsic X-Y-Z Euler angles (θy in ±90°)."""
    R = np.asarray(R, dtype=float)
    tx = np.arctan2(-R[..., 1, 2], R[..., 2, 2])
    ty = np.arcsin(np.clip(R[..., 0, 2], -1.0, 1.0))
    tz = np.arctan2(-R[..., 0, 1], R[..., 0, 0])
    return np.stack([tx, ty, tz], axis=-1)


def _skew(v: np.ndarray) -> np.ndarray:
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def rotvec_to_matrix(rotvec: np.ndarray) -> np.ndarray:
    """Rodrigues: (..., 3) rotation vectors -> (..., 3, 3)."""
    w = np.asarray(rotvec, dtype=float)
    th = np.linalg.norm(w, axis=-1)[..., None, None]
    K = _skew(w)
    return _rodrigues(th, K, K @ K, np.sin(th), np.cos(th))


def _rodrigues(th: np.ndarray, K: np.ndarray, KK: np.ndarray, sin_th: np.ndarray,
               cos_th: np.ndarray, b: np.ndarray | None = None) -> np.ndarray:
    """I + a K + b K² of `rotvec_to_matrix` from its angle, [w]x, [w]x² and sin/cos of the
    angle (shared with `constant_rate_pose`, which computes them too). ``b`` is
    (1 - cos th) / th² if the caller has it and no angle is below 1e-8."""
    small = th < 1e-8
    if small.any():
        a = np.where(small, 1.0 - th**2 / 6.0, sin_th / np.where(small, 1.0, th))
        b = np.where(small, 0.5 - th**2 / 24.0, (1.0 - cos_th) / np.where(small, 1.0, th**2))
    else:  # the where()s' other branch, as they computed it (issue #17: half the calls)
        a = sin_th / th
        if b is None:
            b = (1.0 - cos_th) / th**2
    return _EYE3 + a * K + b * KK


def matrix_to_rotvec(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> (..., 3) rotation vectors (angle < π)."""
    R = np.asarray(R, dtype=float)
    cos_th = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    th = np.arccos(cos_th)
    v = np.stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]],
        axis=-1,
    )
    s = np.sin(th)
    small = s < 1e-8
    if small.any():
        scale = np.where(small, 0.5 + th**2 / 12.0, th / (2.0 * np.where(small, 1.0, s)))
    else:  # the where()'s other branch, as it computed it
        scale = th / (2.0 * s)
    return v * scale[..., None]


def _check_deformation(deformation: np.ndarray) -> np.ndarray:
    d = np.asarray(deformation, dtype=float)
    if d.shape[-1:] != (4,):
        raise ConfigError(f"deformation must have shape (..., 4), got {d.shape}")
    return d


def integrate_joint(
    deformation: np.ndarray,
    length_m: float,
    n_steps: int = N_STEPS_THESIS,
    scheme: str = "midpoint",
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 3.1-3.2: distal-end orientation R (..., 3, 3) and translation p (..., 3) [m].

    The joint is cut into ``n_steps`` segments of length s = L/N; segment i has the rates
    linearly interpolated at its centre u_i = (i + 1/2)/N and rotates by
    R_i = Rx(kx_i/N) Rz(kz_i/N) (the thesis' R_i = R_xi R_yi, its y being our twist z).
    R_joint = Π R_i (eq. 3.1). For the translation (eq. 3.2), ``scheme="eq32"`` steps along the
    orientation *after* segment i exactly as printed (Σ Π_{j<=i} R_j s); ``"midpoint"`` (default)
    steps along the orientation at the segment's centre, the same sum with the step direction
    sampled mid-segment, which is second- instead of first-order accurate in 1/N.
    """
    if scheme not in SCHEMES:
        raise ConfigError(f"unknown scheme {scheme!r}; expected one of {SCHEMES}")
    if n_steps < 1:
        raise ConfigError("n_steps must be >= 1")
    d = _check_deformation(deformation)
    batch = d.shape[:-1]
    kp, kd = d[..., 0:2], d[..., 2:4]
    step = np.array([0.0, 0.0, float(length_m) / n_steps])
    Q = np.broadcast_to(np.eye(3), (*batch, 3, 3)).copy()
    p = np.zeros((*batch, 3))
    for i in range(n_steps):
        u = (i + 0.5) / n_steps
        k = ((1.0 - u) * kp + u * kd) / n_steps  # rotation of this segment
        if scheme == "midpoint":
            Q_mid = Q @ rot_x(0.5 * k[..., 0]) @ rot_z(0.5 * k[..., 1])
            p = p + Q_mid @ step
        Q = Q @ rot_x(k[..., 0]) @ rot_z(k[..., 1])
        if scheme == "eq32":
            p = p + Q @ step
    return Q, p


def joint_transform(
    deformation: np.ndarray,
    length_m: float,
    n_steps: int = N_STEPS_THESIS,
    scheme: str = "midpoint",
) -> np.ndarray:
    """Eq. 3.1-3.2 as a homogeneous transform (..., 4, 4) of the distal end in the proximal."""
    R, p = integrate_joint(deformation, length_m, n_steps, scheme)
    T = np.zeros((*R.shape[:-2], 4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = p
    T[..., 3, 3] = 1.0
    return T


def constant_rate_pose(rotvec: np.ndarray, length_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact pose of a beam with a uniform rotation rate ``rotvec``/L (a pure-moment joint).

    R = exp([w]), p = V(w) L e_z with V the SE(3) left Jacobian; for pure bending this is the
    circular arc of a constant-curvature beam.
    """
    w = np.asarray(rotvec, dtype=float)
    th = np.linalg.norm(w, axis=-1)[..., None, None]
    K = _skew(w)
    KK = K @ K  # (R and V share the angle, [w]x, [w]x² and sin/cos: computed once, #17)
    cos_th, sin_th = np.cos(th), np.sin(th)
    small = th < 1e-6
    if small.any():
        ths = np.where(small, 1.0, th)
        b = np.where(small, 0.5 - th**2 / 24.0, (1.0 - cos_th) / ths**2)
        c = np.where(small, 1.0 / 6.0 - th**2 / 120.0, (th - sin_th) / ths**3)
        R = _rodrigues(th, K, KK, sin_th, cos_th)
    else:  # the where()s' other branch (ths = th), as they computed it
        b = (1.0 - cos_th) / th**2
        c = (th - sin_th) / th**3
        R = _rodrigues(th, K, KK, sin_th, cos_th, b)  # its b is this b: no angle < 1e-8
    V = _EYE3 + b * K + c * KK
    return R, V @ np.array([0.0, 0.0, float(length_m)])


def deformation_from_euler(theta_xyz: np.ndarray) -> np.ndarray:
    """Uniform (pure-moment) deformation whose total rotation best matches ``theta_xyz``.

    The rotation vector of R(θ) gives the uniform rate; its lateral (y) part is dropped because
    the parameterisation ignores the stiff axis (§3.3.1), so θy is not reproduced.
    """
    w = matrix_to_rotvec(euler_xyz_to_matrix(theta_xyz))
    return np.stack([w[..., 0], w[..., 2], w[..., 0], w[..., 2]], axis=-1)


def deformation_from_segments(segment_angles: np.ndarray) -> np.ndarray:
    """Per-segment angles of a simulated flexure chain -> end rates ``[kx_p, kz_p, kx_d, kz_d]``.

    ``segment_angles``: (M,) flexion-only angles or (..., M, 3) angles (θx, θy, θz) of M equal
    revolute segments, proximal first. Segment k's rate (x joint length) is M * angle_k at
    u_k = (k + 1/2)/M; a least-squares line through them is evaluated at u = 0 and u = 1 (the
    thesis' linear interpolation, Fig. 3.6). Lateral (y) angles are dropped (stiff axis).
    """
    a = np.asarray(segment_angles, dtype=float)
    if a.ndim == 1:
        a = np.stack([a, np.zeros_like(a), np.zeros_like(a)], axis=-1)
    if a.ndim < 2 or a.shape[-1] != 3 or a.shape[-2] < 1:
        raise ConfigError(f"segment_angles must be (M,) or (..., M, 3), got {a.shape}")
    m = a.shape[-2]
    rates = m * a[..., [0, 2]]  # (..., M, 2)
    if m == 1:
        r = rates[..., 0, :]
        return np.concatenate([r, r], axis=-1)
    u = (np.arange(m) + 0.5) / m
    A = np.stack([1.0 - u, u], axis=-1)  # rate(u) = (1-u) r_p + u r_d
    pinv = np.linalg.pinv(A)  # (2, M)
    ends = np.einsum("em,...mc->...ec", pinv, rates)  # (..., 2 ends, 2 comps)
    return ends.reshape(*ends.shape[:-2], 4)
