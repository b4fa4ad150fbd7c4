"""Space-sweeper regression: fixed finger traces must give exactly the saved maps.

The reference (test/core/data/space_sweeper_reference_v2.npz) was produced by running this file
as a script (`.venv/bin/python test/core/test_space_sweeper_regression.py --write`) once contact
sets were narrowed below their cells by forward-surface samples. The earlier reference
(the mapper of d28bda6c before any performance work, in git history) was matched
exactly by the in-place splice / pre-merge / compaction kernels before that change of the
algorithm; the new one pins the new behaviour for both implementations. The traces cover 2D and
3D, capsule and box links, a target volume whose root cube sticks out of it, contacts on all or
some links, merge on and off. Compared: the whole leaf table (Morton codes, levels, states),
contact-set membership and statistics, every update's result and the state at random probes,
for the numba kernels and for the pure-numpy fallback.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from grasp_nodes.core.space_sweeper import FingerModel, SpaceSweeper, finger_geometry

pytestmark = pytest.mark.unit

REFERENCE = Path(__file__).resolve().parent / "data" / "space_sweeper_reference_v2.npz"


def _base(dims: int, x: float, y: float, yaw: float, z: float = 0.0):
    if dims == 2:
        return np.array([x, y, yaw])
    T = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = [x, y, z]
    return T


def _tilted(T: np.ndarray, roll: float) -> np.ndarray:
    """Tilt a 3D base about its own x axis, so the links are not axis-aligned in z."""
    c, s = np.cos(roll), np.sin(roll)
    R = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    out = T.copy()
    out[:3, :3] = T[:3, :3] @ R
    return out


def probe_fractions(n: int, dims: int) -> np.ndarray:
    """Low-discrepancy points in [0, 1)^dims (additive recurrence): reproducible, no RNG."""
    phi = {2: 1.324717957244746, 3: 1.220744084605759}[dims]  # generalised golden ratios
    alpha = phi ** -np.arange(1, dims + 1)
    return np.mod(0.5 + np.arange(1, n + 1)[:, None] * alpha[None, :], 1.0)


def scenarios():
    """name -> (SpaceSweeper, list of (pose, contact)) — fixed, deterministic traces."""
    cap = FingerModel()
    box2 = FingerModel(shape="box")
    box3 = FingerModel(shape="box", link_widths=(0.012, 0.010))
    out = {}
    for merge in (True, False):
        sw = SpaceSweeper(2, [-0.12, -0.12], [0.12, 0.12], merge=merge)
        steps = []
        for k in range(120):
            pose = cap.pose(_base(2, -0.06 + 0.001 * k, 0.02 * np.sin(k / 15), -1.2),
                            [0.0, 0.5 + 0.3 * np.sin(k / 9)])
            contact = {30: True, 70: {"distal": True}, 100: ["proximal"], 119: True}.get(k, False)
            steps.append((pose, contact))
        out[f"2d_capsule_merge{int(merge)}"] = (sw, steps)
    sw = SpaceSweeper(2, [-0.07, -0.05], [0.09, 0.06], 0.0007, contact_extent_threshold=0.03)
    steps = [(box2.pose(_base(2, -0.03 + 0.0009 * k, 0.055 - 0.0004 * k, -1.4 + 0.01 * k),
                        [0.1, 0.4 + 0.2 * np.cos(k / 7)]), k in (25, 50, 75)) for k in range(90)]
    out["2d_box_odd_volume"] = (sw, steps)
    sw = SpaceSweeper(3, [-0.1, -0.1, -0.05], [0.1, 0.1, 0.05], 0.001)
    steps = []
    for k in range(60):
        u = k / 60
        T = _tilted(_base(3, -0.05 + 0.1 * u, 0.07 + 0.01 * np.sin(5 * u),
                          -np.pi / 2 - 0.6 + 0.3 * np.sin(7 * u), -0.01 + 0.02 * u), 0.2 * u)
        contact = {20: True, 40: {"distal": True}, 55: ["proximal"]}.get(k, False)
        steps.append((cap.pose(T, [0.0, 0.5 + 0.3 * np.sin(3 * u)]), contact))
    out["3d_capsule"] = (sw, steps)
    sw = SpaceSweeper(3, [-0.1, -0.1, -0.03], [0.1, 0.1, 0.03], 0.0015, merge=True)
    steps = []
    for k in range(40):
        T = _tilted(_base(3, -0.04 + 0.002 * k, 0.05, -1.3 + 0.005 * k, 0.001 * k - 0.02), 0.3)
        steps.append((box3.pose(T, [0.0, 0.6]), k in (15, 30, 39)))
    out["3d_box"] = (sw, steps)
    return out


def run_trace(name: str, sw: SpaceSweeper, steps) -> dict[str, np.ndarray]:
    results = []
    for pose, contact in steps:
        r = sw.update(pose, contact)
        results.append([r.cells_emptied, -1 if r.new_set is None else r.new_set,
                        len(r.classified), r.open_sets])
    closed = sw.finalize()
    sets = sw.contact_sets()
    status_codes = {"open": 0, "location": 1, "bounding": 2, "refuted": 3}
    set_rows = np.array([[s.id, status_codes[s.status], s.n_nodes, s.created_update]
                         for s in sets], np.int64).reshape(-1, 4)
    set_geom = np.array([[s.extent, *(s.centroid if s.centroid is not None
                                      else np.full(sw.dims, np.nan))] for s in sets]
                        ).reshape(-1, 1 + sw.dims)
    t = sw.tree
    probes = t.volume_min + probe_fractions(30000, sw.dims) * (t.volume_max - t.volume_min)
    return {
        f"{name}/codes": t.codes.copy(), f"{name}/levels": t.levels.copy(),
        f"{name}/states": t.states.copy(), f"{name}/results": np.array(results, np.int64),
        f"{name}/closed": np.array(closed, np.int64), f"{name}/sets": set_rows,
        f"{name}/set_geom": set_geom, f"{name}/mem_ijk": sw._mem_ijk.copy(),
        f"{name}/mem_set": sw._mem_set.copy(),
        f"{name}/probe_states": sw.state_at(probes).astype(np.int8),
    }


def produce() -> dict[str, np.ndarray]:
    data = {}
    for name, (sw, steps) in scenarios().items():
        data.update(run_trace(name, sw, steps))
    return data


@pytest.fixture(scope="module")
def reference():
    with np.load(REFERENCE) as f:
        return {k: f[k] for k in f.files}


@pytest.mark.parametrize("compiled", [True, False], ids=["numba", "numpy"])
@pytest.mark.parametrize("name", list(scenarios()))
def test_same_map_as_reference(name, compiled, reference, monkeypatch):
    """Both implementations (numba kernels and the pure-numpy fallback) give the saved map."""
    if compiled and not finger_geometry.HAVE_NUMBA:
        pytest.skip("numba not installed")
    monkeypatch.setattr(finger_geometry, "USE_NUMBA", compiled)
    sw, steps = scenarios()[name]
    got = run_trace(name, sw, steps)
    for key, value in got.items():
        ref = reference[key]
        assert value.shape == ref.shape, key
        if key.endswith("set_geom"):  # floating statistics of identical member sets
            np.testing.assert_allclose(value, ref, rtol=0, atol=1e-12, err_msg=key)
        else:
            np.testing.assert_array_equal(value, ref, err_msg=key)
    n_contact = int(np.sum(got[f"{name}/states"] >= 2))
    assert got[f"{name}/results"][:, 0].sum() > 0 and n_contact > 0  # the trace did something


if __name__ == "__main__":
    if "--write" in sys.argv:
        REFERENCE.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(REFERENCE, **produce())
        print(f"wrote {REFERENCE}")
