"""Contact from compliant-joint deflection (thesis §4.2, Fig. 4.1; i-HY hardware §6.3).

Rule (§4.2): deflection = measured angle - expected free-space angle; contact when
|deflection| >= `angle_threshold_rad`. Artifact (Fig. 4.1b): a deflected finger that slips off
an edge "snaps back" through free space with the angle still past the threshold. During that
return the joint is driven by its own spring, so its acceleration is large and points back
toward rest (a * sign(deflection) < 0) while it moves toward rest fast. A restoring
acceleration above `accel_threshold_rad_s2` together with a return velocity above
`snap_velocity_rad_s` marks a snap-back (the velocity condition keeps the deceleration at the
end of a quick press, which also points toward rest, from being taken for one). Contact is then
suppressed until |deflection| has stayed below the threshold for `settle_s` (the finger rings
through zero a few times before settling). A pressing contact changes the deflection
quasi-statically (hand moving slowly, §4.2: ~v_hand / lever ≈ 0.5 rad/s at 2 cm/s on a 4 cm
link, hence the 1 rad/s velocity default), so it does not trip this.

i-HY finger (§6.3): one tendon spans a proximal pin joint (encoder) and a distal flexure; the
servo spool position s, the proximal angle and the tendon tension T give the distal angle:
    tendon length across the distal joint = s - r_prox (θp - θp0) - T / k_tendon
    θd = θd_rest + that / r_dist            (θp0 = tendon zero, 0 on the open stop)
and in free space the distal spring balances the tendon: θd_free = θd_rest + r_dist T / k_dist.
T comes from the servo load (T = load / r_spool) when given; otherwise from the proximal spring,
T r_prox = k_prox (θp - θp_rest) (θp_rest = -preload/k_prox), which holds only off the stops:
on the open stop T may be anything up to that, on the closing stop anything above (the stop's
reaction is unknown). Within those bounds the model takes the T for which measured and free
agree best, so a free close reads no deflection over the whole travel, and without the load a
press while the proximal link rests on a stop is hidden (a blind spot).
Force (§4.2, J^T F = K Δθ; thesis: JKθ = x × F), quasi-static, force F normal to the link pushing
the finger open (moment arms h_p, h_d about the proximal and distal joints):
    with the load:  δ = -F h_d / k_dist     (only the distal joint's own torque shows)
    without it:     δ = F (c_d h_p / r_prox - h_d / k_dist),  c_d = r_dist/k_dist + 1/(k_t r_dist)
    proximal-link contact at x: h_p = x, h_d = 0;  distal-link contact at x: h_p = x + L_prox
    cos θd, h_d = x. The sign of δ for a distal contact therefore depends on the geometry, and
where the factor vanishes the deflection cannot see the force (a blind spot; F = NaN).
HandInfo.params keys (SI): r_spool_m, r_prox_m, r_dist_m, k_prox_nm_per_rad, k_dist_nm_per_rad;
optional prox_rest_rad, dist_rest_rad (spring rest angles), tendon_zero_prox_rad, prox_open_rad,
proximal_max (stops), prox_stop_tolerance_rad (0.01 rad: "on the stop"), k_tendon_n_per_m
(inf = inextensible), servo_zero_rad, servo_position_unit ("rad" default, or "m" for spool
travel), prox_length_m (joint-to-joint, needed for distal-link forces; defaults to the proximal
link's length). Not modelled: joint friction, tendon friction, dynamics (a step close at full
servo speed reads a transient; the 20 Hz servo sampling lags the 200 Hz encoders).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from grasp_nodes.core.errors import ConfigError

IHY_REQUIRED_KEYS = ("r_spool_m", "r_prox_m", "r_dist_m", "k_prox_nm_per_rad",
                     "k_dist_nm_per_rad")


def contact_force_from_deflection(stiffness_nm_per_rad: float, deflection_rad: float,
                                  lever_m: float) -> float:
    """|F| of a contact normal to a link at `lever_m` from a single compliant joint (§4.2)."""
    if not lever_m > 0:
        raise ValueError(f"lever arm must be > 0 m, got {lever_m!r}")
    return abs(float(stiffness_nm_per_rad) * float(deflection_rad)) / float(lever_m)


def planar_contact_force(joint_xy: np.ndarray, stiffness: np.ndarray, deflection: np.ndarray,
                         contact_xy: np.ndarray) -> np.ndarray:
    """Planar force F at a contact point from J^T F = K Δθ (least squares / min-norm), §4.2."""
    joints = np.asarray(joint_xy, dtype=float).reshape(-1, 2)
    lever = np.asarray(contact_xy, dtype=float).reshape(2) - joints
    jt = np.column_stack([-lever[:, 1], lever[:, 0]])  # row i: torque of F about joint i
    tau = np.asarray(stiffness, dtype=float) * np.asarray(deflection, dtype=float)
    force, *_ = np.linalg.lstsq(jt, tau, rcond=None)
    return force


@dataclass(frozen=True)
class IhyFingerModel:
    """Tendon/spring model of one i-HY finger (§6.3) from HandInfo.params (module doc)."""

    r_spool_m: float
    r_prox_m: float
    r_dist_m: float
    k_prox_nm_per_rad: float
    k_dist_nm_per_rad: float
    prox_rest_rad: float = 0.0  # proximal SPRING rest angle (-preload/k beyond the open stop)
    dist_rest_rad: float = 0.0
    servo_zero_rad: float = 0.0
    servo_position_unit: str = "rad"
    prox_length_m: float = float("nan")
    k_tendon_n_per_m: float = float("inf")  # inf = inextensible tendon
    tendon_zero_prox_rad: float = 0.0  # proximal angle at which zero spool travel is just taut
    prox_open_rad: float = float("-inf")  # proximal open stop (encoder angle); -inf = none
    prox_max_rad: float = float("inf")  # proximal closing stop; inf = none
    stop_tolerance_rad: float = 0.01  # |θp - stop| below this counts as resting on the stop

    @classmethod
    def from_params(cls, params: Mapping, prox_length_m: float = float("nan")) -> IhyFingerModel:
        missing = [k for k in IHY_REQUIRED_KEYS if k not in params]
        if missing:
            raise ConfigError(f"i-HY deflection model needs HandInfo.params {missing}")
        kw = {k: float(params[k]) for k in IHY_REQUIRED_KEYS}
        for k in ("prox_rest_rad", "dist_rest_rad", "servo_zero_rad", "tendon_zero_prox_rad"):
            kw[k] = float(params.get(k, 0.0))
        kw["prox_length_m"] = float(params.get("prox_length_m", prox_length_m))
        kw["k_tendon_n_per_m"] = float(params.get("k_tendon_n_per_m", float("inf")))
        kw["prox_open_rad"] = float(params.get("prox_open_rad", float("-inf")))
        kw["prox_max_rad"] = float(params.get("proximal_max", float("inf")))
        kw["stop_tolerance_rad"] = float(params.get("prox_stop_tolerance_rad", 0.01))
        unit = str(params.get("servo_position_unit", "rad"))
        if unit not in ("rad", "m"):
            raise ConfigError(f"servo_position_unit must be 'rad' or 'm', got {unit!r}")
        positive = (*IHY_REQUIRED_KEYS, "k_tendon_n_per_m")
        bad = [k for k in positive if not (kw[k] > 0 and not np.isnan(kw[k]))]
        bad += [k for k in IHY_REQUIRED_KEYS if not np.isfinite(kw[k])]
        if not kw["stop_tolerance_rad"] >= 0 or kw["prox_max_rad"] <= kw["prox_open_rad"]:
            bad.append("prox_stop_tolerance_rad / proximal_max / prox_open_rad")
        if bad:
            raise ConfigError(f"i-HY params must be finite and > 0 (stops ordered): {bad}")
        return cls(**kw, servo_position_unit=unit)

    def spool_travel(self, servo_position) -> np.ndarray:
        """Tendon taken up by the spool (m) from the servo reading."""
        pos = np.asarray(servo_position, dtype=float)
        if self.servo_position_unit == "m":
            return pos
        return self.r_spool_m * (pos - self.servo_zero_rad)

    def tension_from_load(self, load_nm) -> np.ndarray:
        """Tendon tension (N) from the servo load (N*m) on the spool (§6.3)."""
        return np.maximum(np.asarray(load_nm, dtype=float), 0.0) / self.r_spool_m

    def tension_bounds(self, theta_prox, load_nm=None) -> tuple[np.ndarray, np.ndarray]:
        """Tendon tensions consistent with the readings: the servo load if given; otherwise the
        free-space balance T r_prox = k_prox (θp - rest) of the proximal spring, which holds
        only off the stops: on the open stop any T up to that value, on the closing stop any
        larger T is possible (the stop's reaction is not measured)."""
        tp = np.asarray(theta_prox, dtype=float)
        if load_nm is not None:
            t = np.broadcast_to(self.tension_from_load(load_nm), tp.shape).astype(float)
            return t, t
        t_free = np.maximum(self.k_prox_nm_per_rad * (tp - self.prox_rest_rad), 0.0) / self.r_prox_m
        lo = np.where(tp <= self.prox_open_rad + self.stop_tolerance_rad, 0.0, t_free)
        hi = np.where(tp >= self.prox_max_rad - self.stop_tolerance_rad, np.inf, t_free)
        return lo, hi

    def _solve(self, spool_m, theta_prox, load_nm=None):
        """(tension, measured distal, free distal): measured θd = (s - r_p (θp - θp0) - T/k_t)
        / r_d, free θd = rest + r_d T / k_d; within the tension bounds, T is the one for which
        the two agree best (the deflection nearest zero the readings allow)."""
        tp = np.asarray(theta_prox, dtype=float)
        across0 = np.asarray(spool_m, float) - self.r_prox_m * (tp - self.tendon_zero_prox_rad)
        a = across0 / self.r_dist_m
        b = 1.0 / (self.k_tendon_n_per_m * self.r_dist_m) + self.r_dist_m / self.k_dist_nm_per_rad
        lo, hi = self.tension_bounds(tp, load_nm)
        tension = np.clip(np.maximum(a, 0.0) / b, lo, hi)
        across = across0 - tension / self.k_tendon_n_per_m
        # a slack tendon leaves the distal spring at rest: tendons only pull
        measured = self.dist_rest_rad + np.maximum(across, 0.0) / self.r_dist_m
        free = self.dist_rest_rad + self.r_dist_m * tension / self.k_dist_nm_per_rad
        return tension, measured, free

    # -- per-sample scalar forms (the estimator's 100 Hz x 3 fingers path, issue #17): the
    # operations of the array methods above on Python floats, with numpy's semantics of
    # maximum (the second operand on a tie, NaN kept) and clip (x on a tie, NaN kept), so
    # the same bits (test_deflection_contact compares them)
    def spool_travel_scalar(self, servo_position: float) -> float:
        """`spool_travel` of one float reading."""
        if self.servo_position_unit == "m":
            return servo_position
        return self.r_spool_m * (servo_position - self.servo_zero_rad)

    def tension_bounds_scalar(self, tp: float,
                              load_nm: float | None = None) -> tuple[float, float]:
        """`tension_bounds` of one float proximal angle (and load)."""
        if load_nm is not None:
            t = (load_nm if load_nm > 0.0 or load_nm != load_nm else 0.0) / self.r_spool_m
            return t, t
        t_free = self.k_prox_nm_per_rad * (tp - self.prox_rest_rad)
        t_free = (t_free if t_free > 0.0 or t_free != t_free else 0.0) / self.r_prox_m
        lo = 0.0 if tp <= self.prox_open_rad + self.stop_tolerance_rad else t_free
        hi = np.inf if tp >= self.prox_max_rad - self.stop_tolerance_rad else t_free
        return lo, hi

    def distal_reading_scalar(self, spool_m: float, tp: float,
                       load_nm: float | None = None) -> tuple[float, float]:
        """`distal_reading` (measured distal angle, deflection) of one float reading."""
        across0 = spool_m - self.r_prox_m * (tp - self.tendon_zero_prox_rad)
        a = across0 / self.r_dist_m
        b = 1.0 / (self.k_tendon_n_per_m * self.r_dist_m) + self.r_dist_m / self.k_dist_nm_per_rad
        lo, hi = self.tension_bounds_scalar(tp, load_nm)
        x = (a if a > 0.0 or a != a else 0.0) / b
        if lo != lo or hi != hi:  # a NaN bound: numpy's clip, as the array form
            tension = float(np.clip(x, lo, hi))
        else:
            tension = lo if x < lo else x
            tension = hi if tension > hi else tension
        across = across0 - tension / self.k_tendon_n_per_m
        measured = self.dist_rest_rad + (across if across > 0.0 or across != across
                                         else 0.0) / self.r_dist_m
        free = self.dist_rest_rad + self.r_dist_m * tension / self.k_dist_nm_per_rad
        return measured, measured - free

    def measured_distal(self, spool_m, theta_prox, load_nm=None) -> np.ndarray:
        """Distal angle implied by spool travel, proximal encoder and tendon stretch (§6.3)."""
        return self._solve(spool_m, theta_prox, load_nm)[1]

    def free_distal(self, theta_prox, load_nm=None) -> np.ndarray:
        """Distal angle the springs give in free space (off the stops without a load)."""
        lo, hi = self.tension_bounds(theta_prox, load_nm)
        return self.dist_rest_rad + self.r_dist_m * np.where(np.isfinite(hi), hi, lo) \
            / self.k_dist_nm_per_rad

    def distal_deflection(self, spool_m, theta_prox, load_nm=None) -> np.ndarray:
        """Measured minus free-space distal angle (rad); 0 in free space over the whole range."""
        return self.distal_reading(spool_m, theta_prox, load_nm)[1]

    def distal_reading(self, spool_m, theta_prox, load_nm=None) -> tuple[np.ndarray, np.ndarray]:
        """(measured distal angle, distal deflection) from one solve (a per-sample caller
        wants both)."""
        _, measured, free = self._solve(spool_m, theta_prox, load_nm)
        return measured, measured - free

    def contact_force(self, deflection_rad: float, link_index: int, location_m: float,
                      theta_dist_rad: float = 0.0, load_known: bool = False) -> float:
        """Normal force (N) on the proximal (0) or distal (1) link at `location_m` from its joint.

        Positive = pushing the finger open; NaN where the deflection is blind to the force.
        `load_known`: the deflection was computed with the servo load (module doc).
        """
        if not location_m > 0:
            raise ValueError(f"contact location must be > 0 m from the joint, got {location_m!r}")
        if link_index == 0:
            h_p, h_d = location_m, 0.0
        else:
            h_p = location_m + self.prox_length_m * np.cos(theta_dist_rad - self.dist_rest_rad)
            h_d = location_m
        if load_known:  # δ = -F h_d / k_d: only the distal joint's own torque shows
            per_newton = -h_d / self.k_dist_nm_per_rad
        else:
            c_dist = self.r_dist_m / self.k_dist_nm_per_rad \
                + 1.0 / (self.k_tendon_n_per_m * self.r_dist_m)
            per_newton = c_dist * h_p / self.r_prox_m - h_d / self.k_dist_nm_per_rad
        if not np.isfinite(per_newton) or abs(per_newton) < 1e-9:
            return float("nan")
        return float(deflection_rad / per_newton)


@dataclass
class DeflectionState:
    """Per joint, after a block of samples."""

    in_contact: np.ndarray  # bool
    deflection_rad: np.ndarray  # latest deflection
    snapback: np.ndarray  # bool: suppressed after a snap-back
    onset: np.ndarray  # bool: contact started in this block


class DeflectionContactDetector:
    """Angle threshold + snap-back acceleration threshold, per joint (§4.2, Fig. 4.1)."""

    def __init__(self, joint_names: Sequence[str], angle_threshold_rad: float = 0.05,
                 accel_threshold_rad_s2: float = 100.0, settle_s: float = 0.05,
                 release_ratio: float = 0.7, use_accel_threshold: bool = True,
                 snap_velocity_rad_s: float = 1.0) -> None:
        self.joint_names = tuple(joint_names)
        self.angle_threshold_rad = self.accel_threshold_rad_s2 = 0.0
        self.settle_s = self.release_ratio = self.snap_velocity_rad_s = 0.0
        for k, v in (("angle_threshold_rad", angle_threshold_rad),
                     ("snap_velocity_rad_s", snap_velocity_rad_s),
                     ("accel_threshold_rad_s2", accel_threshold_rad_s2),
                     ("settle_s", settle_s), ("release_ratio", release_ratio)):
            self.set_param(k, v)
        self.use_accel_threshold = bool(use_accel_threshold)
        n = len(self.joint_names)
        self._t = np.nan  # time of the last sample
        self._d = np.zeros(n)  # last deflection
        self._v = np.full(n, np.nan)  # last deflection rate
        self._contact = np.zeros(n, dtype=bool)
        self._suppressed = np.zeros(n, dtype=bool)
        self._quiet_since = np.full(n, np.nan)

    def set_param(self, name: str, value: float) -> None:
        limits = {"angle_threshold_rad": (0.0, np.pi), "accel_threshold_rad_s2": (0.0, np.inf),
                  "settle_s": (0.0, np.inf), "release_ratio": (0.0, 1.0),
                  "snap_velocity_rad_s": (0.0, np.inf)}
        if name not in limits:
            raise ConfigError(f"deflection detector has no parameter {name!r}")
        v = float(value)
        lo, hi = limits[name]
        if not np.isfinite(v) or v <= lo or v > hi:
            raise ConfigError(f"deflection {name} must be finite, in ({lo}, {hi}], got {value!r}")
        setattr(self, name, v)

    @property
    def deflection(self) -> np.ndarray:
        """Latest deflection per joint (rad)."""
        return self._d.copy()

    def process(self, times: np.ndarray, deflection: np.ndarray) -> DeflectionState:
        """Update with samples (times [n], deflection [n, n_joints] rad) in time order."""
        times = np.asarray(times, dtype=float).reshape(-1)
        defl = np.asarray(deflection, dtype=float).reshape(len(times), len(self.joint_names))
        onset = np.zeros(len(self.joint_names), dtype=bool)
        for t, d in zip(times, defl, strict=True):
            if not np.isfinite(t) or not np.all(np.isfinite(d)) or (t <= self._t):
                continue  # skip bad or out-of-order samples
            onset |= self._step(t, d)
        return self.state(onset)

    def state(self, onset: np.ndarray | None = None) -> DeflectionState:
        """State after the last processed sample."""
        if onset is None:
            onset = np.zeros(len(self.joint_names), dtype=bool)
        return DeflectionState(self._contact.copy(), self._d.copy(), self._suppressed.copy(),
                               onset)

    def _step(self, t: float, d: np.ndarray) -> np.ndarray:
        dt = t - self._t if np.isfinite(self._t) else np.nan
        v = (d - self._d) / dt if np.isfinite(dt) else np.full_like(d, np.nan)
        a = (v - self._v) / dt if np.isfinite(dt) else np.full_like(d, np.nan)
        a = np.where(np.isfinite(a), a, 0.0)
        thr = self.angle_threshold_rad
        big = np.abs(d) >= thr
        if self.use_accel_threshold:
            toward_rest = np.where(np.isfinite(v), v, 0.0) * np.sign(d)
            restoring = (a * np.sign(d) < -self.accel_threshold_rad_s2) & big \
                & (toward_rest < -self.snap_velocity_rad_s)
            self._suppressed |= restoring
        below = np.abs(d) < thr
        self._quiet_since = np.where(below, np.where(np.isnan(self._quiet_since), t,
                                                     self._quiet_since), np.nan)
        settled = below & (t - self._quiet_since >= self.settle_s)
        self._suppressed &= ~settled
        was = self._contact.copy()
        hold = np.abs(d) >= thr * self.release_ratio
        self._contact = np.where(big, True, was & hold) & ~self._suppressed
        self._t, self._d, self._v = t, d.copy(), v
        return self._contact & ~was
