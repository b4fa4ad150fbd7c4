"""i-HY distal-flexure deflection from servo travel, proximal encoder and servo load (§6.3).

i-HY distal deflection (§6.3): spool travel from the latest 20 Hz servo sample with the
proximal encoder's angle interpolated to that same instant (the 200 Hz encoder history), and the
tendon tension from the proximal spring balance; so position and angle are of one moment, up to
one servo period old. Extrapolating the servo to the encoder time instead (linear through its
last two samples: still the fallback before the encoder history reaches back to the servo
sample) read a false -0.052 rad at the start of a close from rest, where the two samples have no
slope yet while the encoder already moves: 8 of 60 pinch closes stopped on it (session 10,
helper H2; docs/generality/surface_pinch_defl_on_seed3_session10/comparison.md). On a
stop that balance only bounds the tension, and the servo load (JointSample.effort, N*m) gives
it: the deflection is then taken at the latest servo sample with the encoder angle of that
instant (position, load and angle of one moment; the encoder brings nothing new while the link
rests on its stop), load clipped to the stop's bounds, and the force uses the load-known
statics. Why not the load everywhere: extrapolating the 20 Hz load across the slope break at
the stop arrival read a false 0.06 rad in a free close, and off the stops the spring reading is
~3x more sensitive to a fingertip force and also sees proximal-link forces. Without a load
(effort missing or NaN) a press on a stop stays hidden (`IhyFingerModel`, module doc).

State is bounded: the last two servo samples and ~160 ms of encoder samples per finger.
"""

from __future__ import annotations

import itertools

import numpy as np

from grasp_nodes.core.deflection_contact import IHY_REQUIRED_KEYS, IhyFingerModel
from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.hand_port import HandInfo, JointSample, SensorBatch

_ENC_HISTORY = 32  # encoder samples kept per finger (160 ms at 200 Hz > one servo period)


class IhyDeflectionEstimator:
    """Per-finger distal deflection of a tendon-driven i-HY-type hand (see module doc)."""

    def __init__(self, hand: HandInfo) -> None:
        self._models = _finger_models(hand)
        # finger -> last two servo samples (t, position, load or None)
        self._servo_hist: dict[str, list[tuple[float, float, float | None]]] = {}
        self._enc_hist: dict[str, list[tuple[float, float]]] = {}  # finger -> recent (t, θp)
        self._theta_d: dict[str, float] = {}  # last measured distal angle per finger
        self._load_known: dict[str, bool] = {}  # last deflection computed with the servo load

    @staticmethod
    def applies_to(hand: HandInfo) -> bool:
        """A position-commanded hand whose description carries the tendon model's keys."""
        return hand.actuator_mode == "position" and all(k in hand.params
                                                        for k in IHY_REQUIRED_KEYS)

    @property
    def fingers(self) -> tuple[str, ...]:
        return tuple(self._models)

    def deflections(self, batch: SensorBatch) -> tuple[np.ndarray, tuple[str, ...], np.ndarray]:
        """(encoder times [n], fingers, deflection [n, fingers]) for this batch; NaN where a
        finger has no servo or encoder reading yet."""
        for s in batch.servos:
            self._record_servo(s)
        rows, times = [], []
        for enc in sorted(batch.encoders, key=lambda s: s.t):
            rows.append([self._deflection_at(finger, enc) for finger in self._models])
            times.append(enc.t)
        return (np.array(times), self.fingers,
                np.array(rows, dtype=float).reshape(len(times), len(self._models)))

    def contact_force(self, finger: str, deflection: float, link_index: int,
                      location_along_link: float) -> float:
        """Contact force (N) that `deflection` implies for a contact at a place on a link."""
        model = self._models[finger][0]
        theta_d = self._theta_d.get(finger, model.dist_rest_rad)
        return model.contact_force(deflection, link_index, location_along_link, theta_d,
                                   load_known=self._load_known.get(finger, False))

    def _deflection_at(self, finger: str, enc: JointSample) -> float:
        model, _act, joint = self._models[finger]
        theta_p = _value(enc, joint)
        if theta_p is not None:
            hist = self._enc_hist.setdefault(finger, [])
            if not hist or enc.t > hist[-1][0]:
                hist.append((float(enc.t), theta_p))
                del hist[:-_ENC_HISTORY]
        reading = self._reading(finger, model, theta_p, enc.t)
        if reading is None:
            return np.nan
        spool, theta_p, load = reading
        measured, deflection = model.distal_reading_scalar(spool, theta_p, load)
        self._theta_d[finger] = float(measured)
        self._load_known[finger] = load is not None
        return float(deflection)

    def _reading(self, finger: str, model: IhyFingerModel, theta_p: float | None,
                 t: float) -> tuple[float, float, float | None] | None:
        """(spool travel, proximal angle, servo load or None) to evaluate at encoder time t."""
        hist = self._servo_hist.get(finger)
        if theta_p is None or not hist:
            return None
        lo, hi = model.tension_bounds_scalar(theta_p)
        if lo != hi:  # on a stop: the spring does not give the tension; the load does
            on_stop = self._on_stop_with_load(finger, model, t)
            if on_stop is not None:
                return on_stop
        t_s, pos, _ = hist[-1]  # one instant: the latest servo sample, the encoder angle then
        theta_s = _interp_hist(self._enc_hist.get(finger, []), t_s)
        if theta_s is not None:
            return model.spool_travel_scalar(pos), theta_s, None
        # the encoder history does not reach that sample yet: the servo extrapolated to t
        return model.spool_travel_scalar(self._servo_at(finger, t)), theta_p, None

    def _on_stop_with_load(self, finger, model, t):
        """Latest servo sample at or before t that has a load, with the encoder angle at that
        instant, if the proximal link was on a stop then too; None otherwise."""
        sample = next((h for h in reversed(self._servo_hist.get(finger, []))
                       if h[0] <= t and h[2] is not None), None)
        if sample is None:
            return None
        t_s, pos, load = sample
        theta_s = _interp_hist(self._enc_hist.get(finger, []), t_s)
        if theta_s is None:
            return None
        lo, hi = model.tension_bounds_scalar(theta_s)
        if lo == hi:
            return None
        tension = float(np.clip(model.tension_from_load(load), lo, hi))
        return model.spool_travel_scalar(pos), theta_s, tension * model.r_spool_m

    def _record_servo(self, s: JointSample) -> None:
        for finger, (_, act, _) in self._models.items():
            v = _value(s, act)
            if v is not None:
                hist = self._servo_hist.setdefault(finger, [])
                if not hist or s.t > hist[-1][0]:
                    hist.append((float(s.t), v, _value(s, act, "effort")))
                    del hist[:-2]  # bounded: the last two samples

    def _servo_at(self, finger: str, t: float) -> float | None:
        """Servo position at encoder time t: linear through the last two 20 Hz samples,
        extrapolated at most one servo period (servo data lag the encoders)."""
        hist = self._servo_hist.get(finger, [])
        if not hist:
            return None
        t1, p1, _ = hist[-1]
        if len(hist) == 1:
            return p1
        t0, p0, _ = hist[0]
        dt = float(np.clip(t - t1, -(t1 - t0), t1 - t0))
        return p1 + (p1 - p0) / (t1 - t0) * dt


def _finger_models(hand: HandInfo) -> dict[str, tuple[IhyFingerModel, str, str]]:
    """finger -> (tendon model, servo actuator name, proximal encoder joint name)."""
    act_map = dict(hand.params.get("finger_actuator", {}))
    enc_map = dict(hand.params.get("finger_encoder", {}))
    out = {}
    for finger in hand.fingers:
        act = act_map.get(finger) or next((a for a in hand.actuators
                                           if a.startswith(finger)), None)
        enc = enc_map.get(finger) or next((j for j in hand.encoder_joints
                                           if j.startswith(finger)), None)
        prox = next((lk for lk in hand.links if lk.finger == finger and lk.index == 0), None)
        if act is None or enc is None or prox is None:
            raise ConfigError(f"hand {hand.name}: finger {finger} lacks servo/encoder/link")
        out[finger] = (IhyFingerModel.from_params(hand.params, prox.length_m), act, enc)
    return out


def _interp_hist(hist: list[tuple[float, float]], t: float) -> float | None:
    """Value at t, linear between the recorded samples around it; None outside them."""
    for (ta, va), (tb, vb) in itertools.pairwise(hist):
        if ta <= t <= tb:
            return va + (vb - va) * (t - ta) / (tb - ta)
    if hist and hist[-1][0] == t:
        return hist[-1][1]
    return None


def _value(sample: JointSample, name: str, field_name: str = "position") -> float | None:
    """Finite value of joint `name` in the sample's position (or effort); None if absent."""
    values = getattr(sample, field_name)
    if values is None:
        return None
    try:
        i = sample.names.index(name)
    except ValueError:
        return None
    values = np.asarray(values, dtype=float).reshape(-1)
    if i >= len(values):
        return None
    v = float(values[i])
    return v if np.isfinite(v) else None
