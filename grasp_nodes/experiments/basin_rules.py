"""Offset basins computed per object from the skill's mechanism (thesis §6.2, issue #18).

§6.2: the basin of attraction is "the range of local variation that the system can tolerate for
a given template and still achieve a good grasp": a property of the mechanism AND the object.
Each i-HY rule below is the geometric (fingerwalk: also static) condition its mechanism needs
before it can work at all, evaluated for one object and the simulated hand, less the arm's own
positioning error (the offsets are perception errors added on top of it). They are necessary
conditions (outer bounds), not a prediction that every offset inside succeeds: the benchmark's
offset trials test exactly that.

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
* fingerwalk_pinch (§6.3.3, Alg. 4): the walk of a bar lying along v (the class: round bars
  lying on the table, taken across their diameter a). Power preshape: the walking fingers
  f0 / f1 at palm z = +-z_f (strip centres, 25 mm) on one side, the thumb f2 at palm z 0 on the
  other. Two conditions, one per axis:
  u (geometric, "a three-fingered grasp on the object", §6.3.3): the skill's own closing sweep
  (pregrasp_height "power": the palm kept so the tips' whole sweep stays TABLE_MARGIN_M above
  the table, at least CLEARANCE_M over the top) starts with the open tips ABOVE a bar lower
  than the open hand's reach (a 22 mm bar: tips ~34 mm up), so the near tip comes down beside
  the bar only if it is still outside the bar's near face where it first reaches the bar's top:
  r_top = free_fingertip's inner edge at the first travel where its depth reaches palm - h
  (`edge_at_depth`; the open_hand_enclose rule took the open tips' 90.5 mm, their position
  before they have come down). The far tip must reach the near face below the top (far_reach,
  as every rule): |u| <= min(r_top - a/2, a/2 - reach) - e. As every rule, the bar counts as
  its bounding box (a, h): the corners of a round bar's box are empty, so this is a box's bound.
  v (torque, "when one finger is released, the resulting finger-thumb pinch must be stable
  enough that the object does not ... eject", §6.3.3; §6.3.2: "the gravitational torque that
  can be tolerated is proportional to the coefficient of friction"): every cycle releases
  each walker in turn, so with the palm v along the bar from its centre of mass (a uniform
  rod: its middle) the pinch of the thumb and EITHER walker must carry the bar's weight m g
  (the roll lifts the bar towards the palm, off the table: no secondary support assumed) and
  its moment about the contacts. The contact normals are horizontal (across the bar), so the
  weight is carried by vertical friction at the two contacts (|F| <= mu N each) and a pitch
  moment at each pad's line contact (its overlap l with the bar: |M| <= mu N l / 2, all the
  pressure at the line's ends: an upper estimate); the feasible set must meet
  F_t + F_w = m g, F_t c_t + F_w c_w + M_t + M_w = 0 (moments about the centre of mass; c =
  the centre of each pad's overlap with the bar). N = the tightened tip's normal force, an upper
  estimate from the servo's stall (the tighten stalls it, session 4): tension tau_max / r_spool
  acting at r_prox on the proximal pin, the contact at least the proximal length l_p from the
  pin: N = tau_max r_prox / (r_spool l_p) (the return springs, neglected, only lower it;
  i-HY: 1.2 N m / 10 mm x 10 mm / 71 mm = 16.9 N); mu = the object's (the pads' mu is 1.0 and
  pybullet multiplies the two, config/hands/ihy.yaml finger_mu). Both
  walkers' strips must also meet the bar (the walker rolls it only where it touches it). v is
  scanned outwards from 0 in REACH_STEP_M steps to the first failing offset; less e. A bar
  whose pinch cannot hold it even centred has an empty basin. Not a bound on v: the yaw couple
  of the pinch (thumb and walker z_f apart along the bar, N each: N z_f) is more than the
  pinch's own friction across the bar holds (mu N a) for every bar with mu a < z_f, nearly the
  whole class, at ANY v: the walk leans for it on the table (§6.3.3's "secondary support") or
  the loosened, not opened, walker, and neither gets weaker off the bar's centre.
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

GRAVITY_M_S2 = 9.81

RULES = ("surface_straddle", "open_hand_enclose", "pinch_bracket", "fingerwalk_pinch",
         "measured")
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


def edge_at_depth(info: HandInfo, depth_lo: float) -> float | None:
    """Inner edge of the free fingertip where, closing from the open stop, it first comes
    `depth_lo` below the palm (down to an object's top); None if it never does before the
    proximal closing stop."""
    # skill modules: ~1.2 s of import
    from grasp_nodes.core.skills.ihy_common import free_finger_angles, free_fingertip

    s, q_max = 0.0, float(info.params.get("proximal_max", math.inf))
    while s <= float(info.params.get("travel_max", 0.045)):
        if free_finger_angles(info, s)[0] > q_max:
            return None
        inner, depth = free_fingertip(info, s)
        if depth >= depth_lo:
            return inner
        s += REACH_STEP_M
    return None


def tip_force_bound(info: HandInfo) -> float:
    """Upper estimate of a tightened fingertip's normal force (N, module doc
    fingerwalk_pinch): the servo's stall tension on the proximal pin, the contact at least the
    proximal link's length from it."""
    q = info.params
    try:
        tension = float(q["servo_torque_limit_nm"]) / float(q["r_spool_m"])
        n = tension * float(q["r_prox_m"]) / float(q["prox_length_m"])
    except (KeyError, TypeError, ValueError, ZeroDivisionError) as exc:
        raise ConfigError(f"hand {info.name!r}: no servo/tendon figures for a tip force "
                          f"({exc})") from exc
    if not (math.isfinite(n) and n > 0.0):
        raise ConfigError(f"hand {info.name!r}: tip force bound {n} N is not positive")
    return n


def _overlap(lo: float, hi: float, half: float) -> tuple[float, float] | None:
    """(centre, length) of [lo, hi] on a bar [-half, half]; None if they do not meet."""
    lo, hi = max(lo, -half), min(hi, half)
    return (0.5 * (lo + hi), hi - lo) if hi > lo else None


def pinch_carries(v: float, b: float, weight: float, mu_n: float,
                  strips: dict[str, tuple[float, float]], walkers: tuple[str, ...],
                  thumb: str) -> bool:
    """Whether the thumb and each walker in turn, with the palm centre v along a bar of length
    b from its centre of mass, meet the bar and carry its weight (N) by friction (mu_n = mu N
    per contact): the statics of the module doc (fingerwalk_pinch)."""
    t = _overlap(strips[thumb][0] + v, strips[thumb][1] + v, b / 2)
    pads = [_overlap(strips[f][0] + v, strips[f][1] + v, b / 2) for f in walkers]
    if t is None or any(w is None for w in pads):
        return False
    if weight > 2.0 * mu_n:  # the two contacts' friction cannot carry it at all
        return False
    for c_w, l_w in pads:
        m_max = mu_n * (t[1] + l_w) / 2.0
        # F_t in [weight - mu N, mu N] (so F_w = weight - F_t is within its cone too); the
        # moment F_t c_t + F_w c_w it leaves must be what the pads' pitch moments can cancel
        ends = [f * (t[0] - c_w) + weight * c_w for f in (weight - mu_n, mu_n)]
        if min(ends) > m_max or max(ends) < -m_max:
            return False
    return True


def _walk(geo: HandGeometry, p: dict, a: float, b: float, h: float, skill: str,
          mass_kg: float, mu: float) -> tuple:
    from grasp_nodes.core.skills.base import get_skill_class  # skill registry: ~1.2 s of import
    from grasp_nodes.core.skills.fingerwalk import THUMB, WALK_FINGERS
    from grasp_nodes.core.skills.ihy_common import pregrasp_height

    if not (math.isfinite(mass_kg) and mass_kg > 0.0 and math.isfinite(mu) and mu > 0.0):
        raise ConfigError(f"fingerwalk_pinch: mass {mass_kg} kg and mu {mu} must be positive")
    if not (math.isfinite(b) and b > 0.0):
        raise ConfigError(f"fingerwalk_pinch: bar length {b} m must be positive")
    missing = [f for f in (*WALK_FINGERS, THUMB) if f not in geo.strips]
    if missing:
        raise ConfigError(f"fingerwalk_pinch: hand {geo.name!r} has no finger {missing}")
    cls = get_skill_class(skill)
    palm_z = pregrasp_height(geo.info, cls.height_mode(p), h, cls.approach_reach(geo.info, p))
    top = edge_at_depth(geo.info, palm_z - h)
    reach = far_reach(geo.info, 0.0, palm_z - h)
    u = None if top is None else _sym(_closing_margin(geo, top, reach, a))
    n = tip_force_bound(geo.info)
    weight, mu_n = mass_kg * GRAVITY_M_S2, mu * n
    v_max, v = None, 0.0
    while v <= b / 2 and pinch_carries(v, b, weight, mu_n, geo.strips, WALK_FINGERS, THUMB):
        v_max, v = v, v + REACH_STEP_M  # the strips are symmetric: +v and -v alike
    v_out = None if v_max is None else _sym(v_max - geo.arm_error_m)
    lo, hi = geo.strips[WALK_FINGERS[0]]
    return u, v_out, (
        f"tips reach the top at {_mm(top) if top is not None else 'never'} mm, reach "
        f"{_mm(reach)} mm below it (palm {_mm(palm_z)} mm up); pinch of the thumb and either "
        f"walker (z_f {_mm(abs(lo + hi) / 2)} mm) carries m g {weight:.2f} N with mu N "
        f"{mu_n:.2f} N (N <= {n:.1f} N) to v {_mm(v_max) if v_max is not None else 'none'} "
        f"mm; a {_mm(a)}, b {_mm(b)}, e {_mm(geo.arm_error_m)} mm")


GRASP_RULES = {"surface_straddle": _surface, "open_hand_enclose": _open_hand,
               "pinch_bracket": _pinch, "fingerwalk_pinch": _walk}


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
    extra: tuple = ()
    if basin.rule == "open_hand_enclose":
        extra = (skill,)
    elif basin.rule == "fingerwalk_pinch":  # the pinch's torque needs the mass and friction
        extra = (skill, obj.mass_kg, obj.mu)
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
