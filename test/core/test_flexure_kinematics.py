"""Eq. 3.1-3.2 (thesis §3.3.1): rotation-rate parameterisation integrated along the joint."""

import numpy as np
import pytest

from grasp_nodes.core.flexure_kinematics import (
    constant_rate_pose,
    deformation_from_euler,
    deformation_from_segments,
    euler_xyz_to_matrix,
    integrate_joint,
    joint_transform,
    matrix_to_euler_xyz,
    matrix_to_rotvec,
    rot_x,
    rot_z,
    rotvec_to_matrix,
)

L = 0.017  # §3.2.1 flexure cavity length

pytestmark = pytest.mark.unit


def arc(phi: float) -> np.ndarray:
    """Tip of a constant-curvature beam of length L bent by phi about +x (z turns to -y)."""
    return np.array([0.0, -(L / phi) * (1 - np.cos(phi)), (L / phi) * np.sin(phi)])


@pytest.mark.parametrize("phi_deg", [10.0, 45.0, 61.0])
def test_pure_bending_gives_the_arc(phi_deg):
    phi = np.radians(phi_deg)
    d = np.array([phi, 0.0, phi, 0.0])
    R, p = integrate_joint(d, L)  # N = 5, the thesis' discretisation
    np.testing.assert_allclose(R, rot_x(phi), atol=1e-12)
    err5 = np.linalg.norm(p - arc(phi))
    print(f"flexion {phi_deg}°: N=5 translation error {err5 * 1e6:.1f} µm")
    assert err5 < 0.005 * L
    _, p_fine = integrate_joint(d, L, n_steps=400)
    assert np.linalg.norm(p_fine - arc(phi)) < 1e-6 * L
    _, p_cr = constant_rate_pose(np.array([phi, 0.0, 0.0]), L)
    np.testing.assert_allclose(p_cr, arc(phi), atol=1e-12)
    # the literal eq. 3.2 (step after rotating) is only first-order: visibly worse at N = 5
    _, p_lit = integrate_joint(d, L, scheme="eq32")
    assert np.linalg.norm(p_lit - arc(phi)) > 3 * err5


def test_pure_twist_gives_no_translation():
    psi = np.radians(20.0)
    R, p = integrate_joint(np.array([0.0, psi, 0.0, psi]), L)
    np.testing.assert_allclose(p, [0.0, 0.0, L], atol=1e-15)
    np.testing.assert_allclose(R, rot_z(psi), atol=1e-12)


def test_n5_against_fine_integration_of_a_nonuniform_combined_deformation():
    d = np.radians([[40.0, 15.0, 10.0, -10.0], [-25.0, 20.0, -5.0, 20.0]])
    R_f, p_f = integrate_joint(d, L, n_steps=4000)
    errs = []
    for n in (5, 20):
        R, p = integrate_joint(d, L, n_steps=n)
        dp = np.linalg.norm(p - p_f, axis=1)
        dth = np.degrees(np.linalg.norm(matrix_to_rotvec(np.swapaxes(R, -1, -2) @ R_f), axis=1))
        print(f"N={n}: translation error {dp * 1e3} mm, rotation error {dth} deg")
        errs.append((dp.max(), dth.max()))
    assert errs[0][0] < 0.5e-3 and errs[0][1] < 1.0  # N = 5 is good to < 0.5 mm, < 1°
    assert errs[1][0] < errs[0][0] / 2 and errs[1][1] < errs[0][1] / 2  # converges


def test_bending_direction_and_shear_mode():
    # proximal and distal ends bent opposite ways: an S-shaped (shear-like) mode, Fig. 3.7c
    phi = np.radians(20.0)
    R, p = integrate_joint(np.array([phi, 0.0, -phi, 0.0]), L, n_steps=400)
    np.testing.assert_allclose(R, np.eye(3), atol=1e-9)  # net rotation cancels...
    assert p[1] < -1e-4  # ...but the distal end is displaced sideways (shear)
    assert p[2] < L


def test_transform_shape_and_batch():
    d = np.radians(np.random.default_rng(0).uniform(-30, 30, (7, 4)))
    T = joint_transform(d, L)
    assert T.shape == (7, 4, 4)
    np.testing.assert_allclose(T[:, 3], np.tile([0, 0, 0, 1.0], (7, 1)))
    R1, p1 = integrate_joint(d[3], L)
    np.testing.assert_allclose(T[3, :3, :3], R1)
    np.testing.assert_allclose(T[3, :3, 3], p1)
    with pytest.raises(ValueError):
        integrate_joint(np.zeros(3), L)
    with pytest.raises(ValueError):
        integrate_joint(np.zeros(4), L, scheme="rk4")


def test_rotation_conversions_roundtrip():
    rng = np.random.default_rng(1)
    th = rng.uniform(-1.2, 1.2, (50, 3))
    np.testing.assert_allclose(matrix_to_euler_xyz(euler_xyz_to_matrix(th)), th, atol=1e-12)
    w = rng.uniform(-1.5, 1.5, (50, 3))
    np.testing.assert_allclose(matrix_to_rotvec(rotvec_to_matrix(w)), w, atol=1e-10)


def test_deformation_helpers():
    # a uniform chain of 4 revolute flexion segments is a uniform rate
    phi = np.radians(40.0)
    np.testing.assert_allclose(deformation_from_segments(np.full(4, phi / 4)), [phi, 0, phi, 0])
    # a linear ramp of rates is recovered exactly at both ends
    seg = np.zeros((3, 3))
    seg[:, 0] = [0.1, 0.2, 0.3]
    seg[:, 2] = [0.05, 0.05, 0.05]
    np.testing.assert_allclose(deformation_from_segments(seg), [0.15, 0.15, 1.05, 0.15])
    # lumped Euler angles -> uniform rates; lateral (stiff) part dropped
    d = deformation_from_euler(np.radians([30.0, 0.0, 0.0]))
    np.testing.assert_allclose(d, np.radians([30.0, 0.0, 30.0, 0.0]), atol=1e-12)
    d = deformation_from_euler(np.radians([0.0, 10.0, 0.0]))
    np.testing.assert_allclose(d, 0.0, atol=1e-12)


def test_small_angle_branches_do_not_change_the_other_poses():
    """The no-small-angle fast paths (issue #17) give each pose the bits the where() form gives
    it: a batch computed alone equals the same rows of the batch with zero/tiny angles added
    (which takes the where() form)."""
    from grasp_nodes.core.flexure_kinematics import (
        constant_rate_pose,
        matrix_to_rotvec,
        rotvec_to_matrix,
    )

    rng = np.random.default_rng(7)
    w = rng.normal(size=(50, 3)) * 10 ** rng.uniform(-5, 0.4, (50, 1))
    both = np.concatenate([w, np.zeros((1, 3)), np.full((1, 3), 3e-9), np.full((1, 3), 4e-7)])
    n = len(w)
    assert rotvec_to_matrix(w).tobytes() == rotvec_to_matrix(both)[:n].tobytes()
    R, p = constant_rate_pose(w, 0.017)
    R2, p2 = constant_rate_pose(both, 0.017)
    assert R.tobytes() == R2[:n].tobytes() and p.tobytes() == p2[:n].tobytes()
    Rs = rotvec_to_matrix(both)
    assert matrix_to_rotvec(Rs[:n]).tobytes() == matrix_to_rotvec(Rs)[:n].tobytes()
