"""Offset basins computed per object from the skill's mechanism (thesis §6.2, issue #18).

§6.2: the basin of attraction is "the range of local variation that the system can tolerate for
a given template and still achieve a good grasp": a property of the mechanism AND the object.
Each i-HY rule below is the geometric condition its mechanism needs before it can work at all,
evaluated for one object and the simulated hand, less the arm's own positioning error (the
offsets are perception errors added on top of it). They are necessary conditions (outer
bounds), not a prediction that every offset inside succeeds: the benchmark's offset trials test
exactly that.

In every rule the far finger must also reach the object's near face: |u| <= a/2 - reach - e,
where reach (`far_reach`, negative past the palm centre) is the innermost point the free
fingertip's inner edge attains while closing, as long as the tip is still below the object's
top (surface grasp: within the skill's lift budget max_steps x step_m, the tips scraping the
table; the closes: below the top at the pre-grasp palm height, ihy_common.pregrasp_height;
pinch: below the top with the tips on the table). The near finger's start bound and this one
together: |u| <= min(r_start - a/2, a/2 - reach) - e.

Frame "grasp": u along the direction the fingers close (the palm x of the surface grasp and the
closes, the pinched fingers' palm z for the pinch: across the object's minor axis when it is
elongated, world x when it is nearly round, as the trial protocol sets the palm yaw), v across
it (along the palm). a, b = the object's footprint extents along u, v (its convex hull).

* surface_straddle (§6.3.1, Alg. 2): the preshaped fingertips must land on the table beside
  the object, not on it: r_start = r_pre = inner edge of the preshaped free
  fingertip (ihy_common.free_fingertip at surface_grasp.preshape_travel_m). The skill catches
  only when EVERY finger touches (surface_grasp._all_touching), so each finger's strip across
  the palm must meet the object's v extent: v in [max lo_f - b/2, min hi_f + b/2], shrunk by e.
* open_hand_enclose (§5.4.3): the open fingertips must start outside the object:
  r_start = r_open (free_fingertip at zero travel); v as above (the finger
  strips at the power preshape; the spherical preshape turns f0/f1 towards the palm centre, so
  this is the conservative side).
* pinch_bracket (§6.3.2, Alg. 3): the two pinching fingertips (bases at palm z = +-z_f, the
  centre of f0's strip) must land on both sides of the object: r_start = free_fingertip with
  that base offset at pinch_grasp.preshape_travel_m; along the pads
  the pinch must stay on the object or keep its centre under the pads: |v| <= max(b, w)/2 - e
  (w = the pad width).
* measured (SDM, §2.4): the reactive grid as measured by `grasp reproduce ch2-*`. The §2.4
  protocol starts the hand centred 100 mm in front of the object and moves it in a straight
  line to the offset target, so the hand sweeps across the object on the way: its width does
  not bound the basin (reactive on the 48 mm tube at x = +140 mm: first contact after 34 mm of
  approach, held). No object bound applied.

e = the arm's horizontal error: the Baxter profile's calibration offset + backlash, the larger
axis (config/sim.yaml: 5 + 4 = 9 mm). Finger strips are measured on the simulated hand (link
bounding boxes at the open stop, relative to the palm centre; pybullet adds its ~1 mm margin).

Offsets for the paired comparisons (fixed before any result was seen): one half-axis (u-, u+,
v-, v+) is chosen uniformly among those with at least MIN_EDGE_M of basin, and the magnitude is
uniform in EDGE_BAND x that half-axis' bound: the outer half of the basin, where a
mechanism's margins decide (§5.4.3 probed the "edges of the graspable region"; Fig. 6.9 the
x offsets), never outside it. An object with no half-axis of MIN_EDGE_M has an empty basin:
no offset trial is run for it (reported as such).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from functools import lru_cache

import numpy as np

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.hand_port import HandInfo

RULES = ("surface_straddle", "open_hand_enclose", "pinch_bracket", "measured")
EDGE_BAND = (0.5, 1.0)  # fraction of a half-axis' bound the offset magnitude is drawn from
MIN_EDGE_M = 0.001  # a half-axis with less margin than this carries no offset (arm noise)
ELONGATED_RATIO = 1.2  # as experiments.trial: the palm turns across the minor axis above it
ARMS = {"ihy": "baxter", "sdm": "wam"}


@dataclass(frozen=True)
class HandGeometry:
    """What the rules need of a simulated hand, measured once on a probe scene."""

    name: str
    info: HandInfo
    strips: dict[str, tuple[float, float]]  # finger -> its distal link across the palm (m)
    arm_error_m: float


@lru_cache(maxsize=4)
def hand_geometry(hand: str) -> HandGeometry:
    """Probe the simulated hand at its open stop (no object): distal-link strips across the
    palm (palm lateral axis = world y at yaw 0) relative to the palm centre, and the arm's
    horizontal error (config/sim.yaml profile of the hand's arm)."""
    import pybullet as p  # the simulator only where a trial runs

    from sim_bridge.world import SimConfig, SimWorld  # the simulator only where a trial runs

    arm = ARMS.get(hand.split("_")[0])
    if arm is None:
        raise ConfigError(f"no basin geometry for hand {hand!r}")
    cfg = SimConfig.from_yaml(arm=arm)
    world = SimWorld(cfg)
    try:
        world.load_scene(hand, "none", "free", arm_start=(0.0, 0.0, 0.3, 0.0))
        kw = {"physicsClientId": world.client}
        info = world.hand.info()
        palm_lo, palm_hi = p.getAABB(world.body, world.hand.link_index["palm"], **kw)
        centre_y = 0.5 * (palm_lo[1] + palm_hi[1])
        strips = {}
        for lk in info.links:
            if lk.finger and lk.index == 1:
                lo, hi = p.getAABB(world.body, world.hand.link_index[lk.name], **kw)
                strips[lk.finger] = (lo[1] - centre_y, hi[1] - centre_y)
        ap = cfg.arm_params(arm)
        err = max(abs(float(ap.offset_m[i])) + float(ap.backlash_m[i]) for i in (0, 1))
    finally:
        world.close()
    return HandGeometry(hand, info, strips, err)


@dataclass(frozen=True)
class ObjectBasin:
    """The computed basin of one object for one skill: offset bounds along u and v (m)."""

    rule: str
    frame: str  # "grasp": u, v turned by axis_yaw into world x, y; "hand": the trial's frame
    u: tuple[float, float]
    v: tuple[float, float]
    axis_yaw: float  # world yaw of +u
    a_m: float | None  # object extent along u (None: not used by a measured grid)
    b_m: float | None  # object extent along v
    derivation: str  # the numbers that went in
    nominal_inside: bool = True  # False: a margin is negative, the basin is empty outright

    @property
    def half_axes(self) -> list[tuple[str, float]]:
        """(axis, signed bound) of every half-axis with at least MIN_EDGE_M of basin."""
        out = [("u", self.u[0]), ("u", self.u[1]), ("v", self.v[0]), ("v", self.v[1])]
        return [(k, b) for k, b in out if abs(b) >= MIN_EDGE_M]

    @property
    def empty(self) -> bool:
        return not self.nominal_inside or not self.half_axes

    def to_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}


def closing_axis_yaw(length: float, width: float, yaw: float) -> float:
    """World yaw of the fingers' closing direction as the trial protocol aligns the palm
    (trial._across_minor_axis_yaw): across the minor axis, or world x when nearly round."""
    return yaw + math.pi / 2 if length > ELONGATED_RATIO * width else 0.0


def extents_along(footprint, yaw: float, axis_yaw: float) -> tuple[float, float]:
    """Extents (a along axis_yaw, b across it) of an object-frame footprint at `yaw`."""
    pts = np.asarray(footprint, dtype=float)
    th = axis_yaw - yaw  # the axis in the object's frame
    u = pts @ np.array([math.cos(th), math.sin(th)])
    v = pts @ np.array([-math.sin(th), math.cos(th)])
    return float(u.max() - u.min()), float(v.max() - v.min())


def _sym(m: float) -> tuple[float, float] | None:
    """(-m, m); None when the margin is negative (not even the nominal pose is inside)."""
    return None if m < 0.0 else (-m, m)


def _lateral(geo: HandGeometry, b: float) -> tuple[float, float] | None:
    """v for which every finger's strip meets the object's v extent, less the arm error."""
    lo = max(s[0] for s in geo.strips.values()) - b / 2 + geo.arm_error_m
    hi = min(s[1] for s in geo.strips.values()) + b / 2 - geo.arm_error_m
    return (lo, hi) if lo <= 0.0 <= hi else None


def _mm(x: float) -> str:
    return f"{x * 1e3:.1f}"


REACH_STEP_M = 5e-4  # tendon travel step of the free-fingertip path scan


def far_reach(info: HandInfo, s0: float, depth_lo: float) -> float:
    """Innermost palm-x the free fingertip's inner edge attains while closing from travel s0,
    as long as the tip stays at least `depth_lo` below the palm (below the object's top);
    negative = past the palm centre (inf: never that deep). The tip may start above depth_lo
    and dip below it while closing (the open splay); the scan ends where it rises above again
    or the proximal joint reaches its closing stop (proximal_max)."""
    # skill modules: ~1.2 s of import
    from grasp_nodes.core.skills.ihy_common import free_finger_angles, free_fingertip

    best, s = math.inf, float(s0)
    q_max = float(info.params.get("proximal_max", math.inf))
    while s <= float(info.params.get("travel_max", 0.045)):
        if free_finger_angles(info, s)[0] > q_max:
            break
        inner, depth = free_fingertip(info, s)
        if depth >= depth_lo:
            best = min(best, inner)
        elif best < math.inf:  # rose above it again after being below
            break
        s += REACH_STEP_M
    return best


def _closing_margin(geo: HandGeometry, start: float, reach: float, a: float) -> float:
    """u margin: the near tip starts outside the object (start - a/2) and the far tip reaches
    its near face (a/2 - reach), less the arm error."""
    return min(start - a / 2, a / 2 - reach) - geo.arm_error_m


def _surface(geo: HandGeometry, p: dict, a: float, b: float, h: float) -> tuple:
    from grasp_nodes.core.skills.ihy_common import free_fingertip  # skill modules: ~1.2 s of import

    s0 = p["preshape_travel_m"]
    start, depth = free_fingertip(geo.info, s0)
    lift = p["max_steps"] * p["step_m"]  # the tips scrape the table while the palm rises
    reach = far_reach(geo.info, s0, depth - lift)
    u, v = _sym(_closing_margin(geo, start, reach, a)), _lateral(geo, b)
    return u, v, (f"preshaped tips' inner edges {_mm(start)} mm, reach {_mm(reach)} mm within "
                  f"{_mm(lift)} mm of lift, a {_mm(a)}, b {_mm(b)}, e {_mm(geo.arm_error_m)} mm")


def _open_hand(geo: HandGeometry, p: dict, a: float, b: float, h: float, skill: str) -> tuple:
    from grasp_nodes.core.skills.base import get_skill_class  # skill registry: ~1.2 s of import
    from grasp_nodes.core.skills.ihy_common import free_fingertip, pregrasp_height

    cls = get_skill_class(skill)
    palm_z = pregrasp_height(geo.info, cls.height_mode(p), h, cls.approach_reach(geo.info, p))
    start = free_fingertip(geo.info, 0.0)[0]
    reach = far_reach(geo.info, 0.0, palm_z - h)
    u, v = _sym(_closing_margin(geo, start, reach, a)), _lateral(geo, b)
    return u, v, (f"open tips' inner edges {_mm(start)} mm, reach {_mm(reach)} mm below the "
                  f"top (palm {_mm(palm_z)} mm up), a {_mm(a)}, b {_mm(b)}, "
                  f"e {_mm(geo.arm_error_m)} mm")


def _pinch(geo: HandGeometry, p: dict, a: float, b: float, h: float) -> tuple:
    from grasp_nodes.core.skills.ihy_common import free_fingertip  # skill modules: ~1.2 s of import
    from grasp_nodes.core.skills.pinch_grasp import PINCH_FINGERS  # skill modules: ~1.2 s of import

    lo, hi = geo.strips[PINCH_FINGERS[0]]
    z_f, w = abs(lo + hi) / 2, hi - lo
    pinched = replace(geo.info, params={**geo.info.params, "finger_base_x_m": z_f})
    s0 = p["preshape_travel_m"]
    start, table = free_fingertip(pinched, s0)  # the descent stops with the tips on the table
    reach = far_reach(pinched, s0, table - h)
    u = _sym(_closing_margin(geo, start, reach, a))
    v = _sym(max(b, w) / 2 - geo.arm_error_m)
    return u, v, (f"pinch tips' inner edges {_mm(start)} mm (bases at {_mm(z_f)} mm), reach "
                  f"{_mm(reach)} mm below the top, pads {_mm(w)} mm, a {_mm(a)}, b {_mm(b)}, "
                  f"e {_mm(geo.arm_error_m)} mm")


GRASP_RULES = {"surface_straddle": _surface, "open_hand_enclose": _open_hand,
               "pinch_bracket": _pinch}


def object_basin(basin, skill: str, hand: str, obj) -> ObjectBasin:
    """The basin `basin` (object_classes.Basin) computed for one sampled object."""
    from grasp_nodes.experiments.trial import cls_defaults  # trial machinery: ~1.5 s of import

    if basin.rule in (None, "measured"):
        return ObjectBasin(basin.rule or "static", basin.frame, tuple(basin.x), tuple(basin.y),
                           0.0, None, None, "as measured / assumed (source)")
    if basin.rule not in GRASP_RULES:
        raise ConfigError(f"basin {basin.name!r}: unknown rule {basin.rule!r} ({RULES})")
    axis = closing_axis_yaw(obj.length_m, obj.width_m, obj.yaw_rad)
    a, b = extents_along(obj.footprint_m, obj.yaw_rad, axis)
    rule, geo, p = GRASP_RULES[basin.rule], hand_geometry(hand), cls_defaults(skill)
    extra = (skill,) if basin.rule == "open_hand_enclose" else ()
    u, v, why = rule(geo, p, a, b, obj.height_m, *extra)
    inside = u is not None and v is not None
    return ObjectBasin(basin.rule, "grasp", u or (0.0, 0.0), v or (0.0, 0.0), axis, a, b, why,
                       inside)


def draw_edge_offset(ob: ObjectBasin, rng: np.random.Generator) -> list[float] | None:
    """One offset (dx, dy, dyaw) in the outer band of the basin (module doc); None if empty."""
    axes = ob.half_axes
    if ob.empty:
        return None
    axis, bound = axes[int(rng.integers(len(axes)))]
    m = math.copysign(float(rng.uniform(*EDGE_BAND)) * abs(bound), bound)
    u, v = (m, 0.0) if axis == "u" else (0.0, m)
    if ob.frame == "grasp":
        c, s = math.cos(ob.axis_yaw), math.sin(ob.axis_yaw)
        u, v = c * u - s * v, s * u + c * v
    return [round(u, 5), round(v, 5), 0.0]
