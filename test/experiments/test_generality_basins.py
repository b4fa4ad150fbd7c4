"""Offset basins computed per object from the mechanism (experiments.basin_rules, issue #18)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grasp_nodes.core.object_classes import load_object_classes
from grasp_nodes.core.skills.ihy_common import free_fingertip
from grasp_nodes.experiments import basin_rules as br
from grasp_nodes.experiments import generality as gen
from grasp_nodes.experiments.object_sampler import SampledObject
from grasp_nodes.experiments.trial import cls_defaults

pytestmark = pytest.mark.unit


def box(length: float, width: float, yaw: float = 0.0, index: int = 0) -> SampledObject:
    hull = ((-length / 2, -width / 2), (length / 2, -width / 2), (length / 2, width / 2),
            (-length / 2, width / 2))
    return SampledObject(index, "surface", "box", length, width, 0.03, 0.1, 0.5, yaw, 0.0,
                         f"box:x={length},y={width},z=0.03,mass=0.1,yaw={yaw}", "box", hull)


@pytest.fixture(scope="module")
def catalog():
    return load_object_classes()


@pytest.fixture(scope="module")
def ihy():
    return br.hand_geometry("ihy")


def test_the_probe_measures_the_finger_layout_of_the_hand(ihy):
    """f0 / f1 either side of the thumb, ~25 mm out, a finger width wide (pybullet's AABB
    margin included); the arm error is the Baxter profile's offset + backlash."""
    lo0, hi0 = ihy.strips["f0"]
    lo1, hi1 = ihy.strips["f1"]
    lo2, hi2 = ihy.strips["f2"]
    assert (lo0 + hi0) / 2 == pytest.approx(-(lo1 + hi1) / 2, abs=1e-3)
    assert abs(lo0 + hi0) / 2 == pytest.approx(0.025, abs=1e-3)
    assert (lo2 + hi2) / 2 == pytest.approx(0.0, abs=1e-3)
    assert 0.022 <= hi0 - lo0 <= 0.026
    assert ihy.arm_error_m == pytest.approx(0.009)


def test_surface_basin_is_the_straddle_of_the_preshaped_tips(catalog, ihy):
    basin = catalog.basin_for_skill("surface_grasp")
    p = cls_defaults("surface_grasp")
    r, table = free_fingertip(ihy.info, p["preshape_travel_m"])
    assert r == pytest.approx(0.052, abs=1e-3)
    reach = br.far_reach(ihy.info, p["preshape_travel_m"], table - p["max_steps"] * p["step_m"])
    assert reach < 0.0  # the scraping tips reach past the palm centre
    e = ihy.arm_error_m
    reach_in = max(s[0] for s in ihy.strips.values())  # the pair's inner strip edge, ~13 mm
    for length, width in ((0.114, 0.034), (0.10, 0.06), (0.08, 0.08)):
        ob = br.object_basin(basin, "surface_grasp", "ihy", box(length, width))
        a, b = (width, length) if length > 1.2 * width else (length, width)
        assert ob.a_m == pytest.approx(a) and ob.b_m == pytest.approx(b)
        assert ob.u == pytest.approx((-1, 1) * np.array(max(0.0, min(r - a / 2, a / 2 - reach)
                                                                - e)))
        assert ob.v == pytest.approx((-1, 1) * np.array(max(0.0, b / 2 - reach_in - e)))
    # a wider object leaves less straddle; the widest of the class none
    narrow = br.object_basin(basin, "surface_grasp", "ihy", box(0.12, 0.05))
    wide = br.object_basin(basin, "surface_grasp", "ihy", box(0.12, 0.08))
    widest = br.object_basin(basin, "surface_grasp", "ihy", box(0.13, 0.086))
    assert narrow.u[1] > wide.u[1] >= widest.u[1] == 0.0


def test_an_object_the_mechanism_cannot_take_has_an_empty_basin_and_no_offset_trial(catalog):
    basin = catalog.basin_for_skill("surface_grasp")
    ob = br.object_basin(basin, "surface_grasp", "ihy", box(0.03, 0.03))  # f0/f1 miss it
    assert not ob.nominal_inside and ob.empty  # the lateral margin is negative
    assert br.draw_edge_offset(ob, np.random.default_rng(0)) is None


def test_offsets_lie_in_the_outer_band_of_one_half_axis_turned_into_the_world(catalog):
    rng = np.random.default_rng(1)
    basin = catalog.basin_for_skill("contact_relative_close")
    seen = set()
    for i in range(300):
        yaw = float(rng.uniform(-math.pi, math.pi))
        ob = br.object_basin(basin, "contact_relative_close", "ihy",
                             box(float(rng.uniform(0.06, 0.12)), 0.045, yaw, i))
        assert ob.axis_yaw == pytest.approx(yaw + math.pi / 2)  # across the minor axis
        dx, dy, dyaw = br.draw_edge_offset(ob, rng)
        c, s = math.cos(ob.axis_yaw), math.sin(ob.axis_yaw)
        u, v = c * dx + s * dy, -s * dx + c * dy
        assert dyaw == 0.0 and min(abs(u), abs(v)) < 1e-4  # on one axis
        axis, m = ("u", u) if abs(u) > abs(v) else ("v", v)
        lo, hi = ob.u if axis == "u" else ob.v
        bound = hi if m > 0 else lo
        assert br.EDGE_BAND[0] * abs(bound) - 1e-4 <= abs(m) <= abs(bound) + 1e-4
        seen.add((axis, m > 0))
    assert len(seen) == 4


def test_paired_skills_share_the_computed_offsets_and_empty_basins_skip_offsets(tmp_path,
                                                                                catalog):
    spec = gen.GeneralitySpec(("contact_relative_close", "open_loop_close", "pinch_grasp"), 6,
                              seed=0)
    tasks = gen.make_tasks(spec, catalog, tmp_path)
    by = {(t["skill"], t["object_index"], t["condition"]): t for t in tasks}
    for i in range(6):
        a = by.get(("contact_relative_close", i, "offset"))
        b = by.get(("open_loop_close", i, "offset"))
        assert (a is None) == (b is None)
        if a is not None:
            assert a["offset"] == b["offset"] and a["object_basin"] == b["object_basin"]
    for t in tasks:
        assert t["object_basin"]["rule"] in br.RULES
        if t["condition"] == "nominal":
            assert t["offset"] == [0.0, 0.0, 0.0]
    sdm = gen.make_tasks(gen.GeneralitySpec(("reactive_align_grasp",), 3, seed=0), catalog,
                         tmp_path)
    for t in sdm:  # the measured grid, in the trial's own frame, from its outer band
        if t["condition"] == "offset":
            dx, dy, _ = t["offset"]
            assert (abs(dx) >= 0.07 - 1e-4 and dy == 0.0) or \
                (dx == 0.0 and (dy <= -0.03 + 1e-4 or dy >= 0.035 - 1e-4))
