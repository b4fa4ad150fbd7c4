"""Fingerwalk's own offset basin (basin_rules fingerwalk_pinch, issue #18): core-level, no trial."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.object_classes import load_object_classes
from grasp_nodes.core.skills.base import get_skill_class
from grasp_nodes.core.skills.ihy_common import pregrasp_height
from grasp_nodes.experiments import basin_rules as br
from grasp_nodes.experiments import generality as gen
from grasp_nodes.experiments.object_sampler import SampledObject
from grasp_nodes.experiments.trial import cls_defaults

pytestmark = pytest.mark.unit


def rod(length: float, diameter: float, mass: float = 0.1, mu: float = 0.5,
        yaw: float = 0.0) -> SampledObject:
    """A bar lying along its length (the fingerwalk class' compound:rod)."""
    hull = ((-length / 2, -diameter / 2), (length / 2, -diameter / 2),
            (length / 2, diameter / 2), (-length / 2, diameter / 2))
    return SampledObject(0, "fingerwalk", "compound:rod", length, diameter, diameter, mass, mu,
                         yaw, 0.0, "rod", "rod", hull)


@pytest.fixture(scope="module")
def basin():
    return load_object_classes().basin_for_skill("fingerwalk")


@pytest.fixture(scope="module")
def ihy():
    return br.hand_geometry("ihy")


def test_fingerwalk_uses_its_own_rule(basin):
    assert basin.rule == "fingerwalk_pinch" and basin.frame == "grasp"
    assert "fingerwalk_pinch" in br.RULES


def test_tip_force_is_the_servo_stall_on_the_proximal_pin(ihy):
    # 1.2 N m / 10 mm spool = 120 N of tendon, x 10 mm / 71 mm (config/hands/ihy.yaml)
    assert br.tip_force_bound(ihy.info) == pytest.approx(1.2 / 0.01 * 0.01 / 0.071, rel=1e-6)


def test_the_pinch_statics_by_hand():
    """Thumb at 0, walkers at +-25 mm, 24 mm pads, a long bar (no overhang): releasing the walker
    nearer the centre of mass leaves the far one, and the thumb's friction carries
    W (v + D) - D mu N <= mu N (l_t + l_w) / 2, so v_max = mu N (D + 24 mm) / W - D."""
    strips = {"f0": (0.013, 0.037), "f1": (-0.037, -0.013), "f2": (-0.012, 0.012)}
    mu_n, weight = 2.0, 1.0
    v_max = mu_n * (0.025 + 0.024) / weight - 0.025  # 73 mm
    args = (0.4, weight, mu_n, strips, ("f0", "f1"), "f2")
    assert br.pinch_carries(0.0, *args)
    assert br.pinch_carries(v_max - 1e-3, *args)
    assert not br.pinch_carries(v_max + 1e-3, *args)
    assert br.pinch_carries(-(v_max - 1e-3), *args)  # mirrored
    # heavier than the two contacts' friction: not even centred
    assert not br.pinch_carries(0.0, 0.4, 2 * mu_n + 0.1, mu_n, strips, ("f0", "f1"), "f2")
    # the far walker's strip off the bar's end: no contact to roll it with
    assert br.pinch_carries(0.2 - 0.013 - 1e-3, 0.4, 0.01, mu_n, strips, ("f0", "f1"), "f2")
    assert not br.pinch_carries(0.2 - 0.013 + 1e-3, 0.4, 0.01, mu_n, strips, ("f0", "f1"), "f2")


def test_a_known_bar_has_known_bounds(basin, ihy):
    """A 120 x 30 mm bar, 100 g, mu 0.5: u from the walk's own sweep and the far tip's reach, v
    from the walkers' strips (the pinch's friction is far above its weight)."""
    e = ihy.arm_error_m
    p = cls_defaults("fingerwalk")
    cls = get_skill_class("fingerwalk")
    bar = rod(0.12, 0.03)
    ob = br.object_basin(basin, "fingerwalk", "ihy", bar)
    assert ob.rule == "fingerwalk_pinch" and ob.nominal_inside
    assert ob.axis_yaw == pytest.approx(math.pi / 2)  # the fingers close across the bar
    assert ob.a_m == pytest.approx(0.03) and ob.b_m == pytest.approx(0.12)
    palm = pregrasp_height(ihy.info, cls.height_mode(p), 0.03, cls.approach_reach(ihy.info, p))
    top = br.edge_at_depth(ihy.info, palm - 0.03)
    reach = br.far_reach(ihy.info, 0.0, palm - 0.03)
    assert 0.0 < top < ihy.info.params["open_finger_reach_m"]  # the tips come down to it
    assert ob.u == pytest.approx((-1, 1) * np.array(min(top - 0.015, 0.015 - reach) - e))
    assert ob.u[1] == pytest.approx(0.0393, abs=1e-3)  # computed once: the far reach decides
    inner = ihy.strips["f0"][0]  # the walker strip's inner edge, ~13 mm
    assert ob.v == pytest.approx((-1, 1) * np.array(0.06 - inner - e), abs=br.REACH_STEP_M)
    assert ob.v[1] == pytest.approx(0.038, abs=1e-3)


def test_a_heavy_slippery_bar_is_bounded_by_the_pinch_torque(basin, ihy):
    """390 g (the class' payload), mu 0.3, a 200 x 30 mm bar (long, so no pad overhangs its end
    before the bound): the strips would allow 78 mm; the thumb-walker pinch carries the weight
    only to mu N (D + (l_t + l_w)/2) / W - D."""
    ob = br.object_basin(basin, "fingerwalk", "ihy", rod(0.2, 0.03, mass=0.39, mu=0.3))
    mu_n, weight = 0.3 * br.tip_force_bound(ihy.info), 0.39 * br.GRAVITY_M_S2
    lo0, hi0 = ihy.strips["f0"]
    lo2, hi2 = ihy.strips["f2"]
    d = (lo0 + hi0) / 2 - (lo2 + hi2) / 2
    v_max = mu_n * (d + ((hi0 - lo0) + (hi2 - lo2)) / 2) / weight - d
    assert ob.v[1] == pytest.approx(v_max - ihy.arm_error_m, abs=br.REACH_STEP_M)
    assert ob.v[1] < 0.1 - ihy.strips["f0"][0] - ihy.arm_error_m - 0.03
    light = br.object_basin(basin, "fingerwalk", "ihy", rod(0.2, 0.03, mass=0.05, mu=0.3))
    assert light.v[1] > ob.v[1] and light.u == ob.u  # mass moves v only


def test_a_bar_the_pinch_cannot_hold_has_an_empty_basin(basin):
    ob = br.object_basin(basin, "fingerwalk", "ihy", rod(0.12, 0.03, mass=5.0, mu=0.05))
    assert not ob.nominal_inside and ob.empty
    assert br.draw_edge_offset(ob, np.random.default_rng(0)) is None


@pytest.mark.parametrize("mass, mu", [(0.0, 0.5), (-0.1, 0.5), (0.1, 0.0), (math.nan, 0.5),
                                      (0.1, math.inf)])
def test_bad_mass_or_friction_is_a_config_error(basin, mass, mu):
    with pytest.raises(ConfigError):
        br.object_basin(basin, "fingerwalk", "ihy", rod(0.12, 0.03, mass=mass, mu=mu))


def test_a_hand_without_servo_figures_is_a_config_error(ihy):
    params = {k: v for k, v in ihy.info.params.items() if k != "servo_torque_limit_nm"}
    with pytest.raises(ConfigError):
        br.tip_force_bound(replace(ihy.info, params=params))
    with pytest.raises(ConfigError):
        br.tip_force_bound(replace(ihy.info, params={**ihy.info.params, "r_spool_m": 0.0}))


def test_generality_fingerwalk_draws_its_offsets_from_the_rule(tmp_path, basin):
    catalog = load_object_classes()
    tasks = gen.make_tasks(gen.GeneralitySpec(("fingerwalk",), 6, seed=11), catalog, tmp_path)
    offsets = [t for t in tasks if t["condition"] == "offset"]
    assert offsets
    for t in offsets:
        ob = t["object_basin"]
        assert t["basin"] == "fingerwalk_pinch" and ob["rule"] == "fingerwalk_pinch"
        c, s = math.cos(ob["axis_yaw"]), math.sin(ob["axis_yaw"])
        dx, dy, _ = t["offset"]
        u, v = c * dx + s * dy, -s * dx + c * dy
        lo, hi = ob["u"] if abs(u) > abs(v) else ob["v"]
        m = u if abs(u) > abs(v) else v
        bound = hi if m > 0 else lo
        assert br.EDGE_BAND[0] * abs(bound) - 1e-4 <= abs(m) <= abs(bound) + 1e-4
