"""Concave region mapping by fingertip tracing (§4.3.3, Fig. 4.3c-d) on the `u_channel`.

Fig. 4.3c: a finger stroked across a concavity bridges its mouth; Fig. 4.3d: with the fingertip
leading, the tip reaches into the concave region. The exploration's fingertip pass
(`tip_passes=1`) runs a fan of tip-leading approach lines planned from the request only; here
the map must then hold CONTACT nodes on the channel's inner floor and inner walls.

The `u_channel` (config/objects.yaml) is not a thesis object: a generic U (inner gap 40 mm x
30 mm deep, opening towards object -y) sized so the 15 mm test finger fits. Ground truth is used
only by these checks (probe = true finger poses; the true geometry below), never by the map.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from grasp_nodes.core.space_sweeper import CONTACT, SpaceSweeper
from grasp_nodes.core.space_sweeper.map_io import load_map
from grasp_nodes.experiments.mapping import explore

from .test_grasp_map import TrueFinger, _contacts_csv

pytestmark = [pytest.mark.integration, pytest.mark.long(45)]

RES = 0.002  # coarse nodes to keep the run short (thesis §4.3.4: 1 mm)
GAP_HALF_X = 0.020  # u_channel inner walls at x = +-20 mm (object frame)
FLOOR_Y = 0.005  # inner floor at y = +5 mm
MOUTH_Y = -0.025  # the opening at y = -25 mm
# encoder 0.5° over the 60 mm distal link (§4.3.4 tracker precision) ≈ 0.5 mm, + half a node
# diagonal: how far a node centre may sit from the surface it touched
BOUND = 0.06 * math.radians(0.5) + RES / 2 * math.sqrt(2)


def test_fingertip_pass_maps_the_inside_of_a_u_channel(tmp_path):
    truth = TrueFinger(2)
    params = {"n_directions": 1, "tip_passes": 1, "tip_fan": 5, "tip_fan_m": 0.008}
    metrics = explore("u_channel", 2, RES, seed=0, out_dir=tmp_path, probe=truth,
                      params=params)
    assert metrics["run"]["skill"]["outcome"] == "success"
    sw = SpaceSweeper(2, metrics["volume_min"], metrics["volume_max"], RES)
    load_map(sw, tmp_path / "map.npz")
    centres, sizes, states = sw.leaves()
    m = states == CONTACT
    centres, sizes = centres[m], sizes[m]
    assert len(centres) > 0
    # nothing the finger passed through is CONTACT (a contact cell only touched its surface)
    depth = truth.deepest_inside(centres)
    assert np.all(depth <= 0.5 * sizes * math.sqrt(2) + 1e-9), depth.max()
    err = metrics["error"]
    assert err["max_depth_inside_m"] <= RES  # no CONTACT node inside by more than one node
    # a compound: every contact node within two node sizes of its true surface (trimesh
    # signed distance to the three boxes, `object_geometry`)
    assert err["n_contact_nodes"] == len(centres) and err["max_m"] <= 2 * RES

    rows = _contacts_csv(tmp_path / "contacts.csv")  # object frame
    x, y = rows[:, 0], rows[:, 1]
    inside_gap_x = np.abs(x) < GAP_HALF_X - BOUND
    floor = inside_gap_x & (np.abs(y - FLOOR_Y) <= BOUND)
    walls = ((np.abs(np.abs(x) - GAP_HALF_X) <= BOUND) & (y > MOUTH_Y + BOUND)
             & (y < FLOOR_Y - BOUND))
    assert floor.sum() >= 1, rows[:, :2]
    assert walls.sum() >= 1, rows[:, :2]
    # the inner floor contacts lie at the floor's true depth: the tip reached it
    assert np.all(np.abs(y[floor] - FLOOR_Y) <= BOUND)
    print(f"\nu_channel: {floor.sum()} inner-floor and {walls.sum()} inner-wall contact nodes "
          f"of {len(rows)}; error max {err['max_m'] * 1e3:.2f} mm mean "
          f"{err['mean_m'] * 1e3:.2f} mm (thesis block 0.9 mm at 1 mm nodes, §4.3.4), deepest "
          f"inside {err['max_depth_inside_m'] * 1e3:.2f} mm, {metrics['counts']['nodes']} "
          f"nodes at {RES * 1e3:.0f} mm, sets {metrics['contact_sets']}, max planar force "
          f"{metrics['run']['skill']['max_planar_force_n']:.0f} N, "
          f"sim {metrics['run']['sim_time_s']:.0f} s")
