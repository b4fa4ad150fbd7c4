"""Hand-level contact detection: piezo (§2.2-2.3) + taxels (§5.3-5.4) + deflection (§4.2, §6.3).

`HandContactDetector.update(batch)` turns one control tick's `SensorBatch` into a
`HandContactState`: per link whether it is in contact, which sensors say so, onset/removal
events, location along the link, force, piezo SNR and joint deflection; plus an error state:

* "sensor_stale": a stream this hand is supposed to deliver (piezo pads, taxels, proximal
  encoders, servos, flexure sensors) delivered nothing for longer than its timeout, in sensor
  time. Contact from the remaining streams is still reported, but the flag says the state is
  not to be trusted (silence never reads as "no contact forever").
* "ambiguous": the §2.3 truth table judged a burst of piezo onsets to be indeterminate contact
  over a large region of the hand; held for `truth_table.ambiguous_hold_s`.

Fusion rules. Piezo pads only see transients, so a pad's contact is a latch: set by an onset,
cleared by a removal (or after `piezo.latch_timeout_s` if > 0). Taxels and deflection are
static and report contact directly. A link is in contact if any source says so. Event =
"onset" when a piezo onset fired on the link or its fused contact rose during this update,
"removal" when a piezo removal fired or the contact fell. Location and force come from the
taxels (force-weighted centroid, summed force); with deflection only they are NaN (the location
is unknown, so J^T F = K Δθ cannot be solved; see `deflection_force`). A finger's distal
deflection is attributed to its distal link unless only its proximal link has tactile contact.
When the truth table finds a sharp contact on one finger, the latches of that finger's other
pads (ringing) are cleared.

i-HY distal deflection (§6.3): `ihy_deflection.IhyDeflectionEstimator` (servo history,
spring balance, servo load on the stops).

Per-sample cost is O(channels); state is bounded (a few numbers per channel).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from grasp_nodes.core import param_schema
from grasp_nodes.core.contact_truth_table import ContactTruthTable, OnsetWindow, Verdict
from grasp_nodes.core.deflection_contact import DeflectionContactDetector
from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.hand_port import HandInfo, SensorBatch
from grasp_nodes.core.ihy_deflection import IhyDeflectionEstimator
from grasp_nodes.core.param_schema import ParamSchema, ParamSpec
from grasp_nodes.core.piezo_contact import BASELINE_MODES, PiezoContactDetector
from grasp_nodes.core.tactile_contact import TactileContactDetector

SOURCES = ("piezo", "tactile", "deflection")
STREAM_TOPICS = {  # stream -> default topic name reported in stale_inputs (docs/design.md)
    "piezo": "/hand/piezo",
    "taxels": "/hand/taxels",
    "encoders": "/hand/joint_states",
    "servos": "/hand/servo_states",
    "flexure": "/hand/flexure",
}

_WHERE = {"piezo": "§2.2 piezofilm signal/noise detector",
          "truth_table": "§2.3 contact truth table",
          "tactile": "§5.3-5.4 barometer taxels",
          "deflection": "§4.2/§6.3 joint-deflection contact",
          "stale": "sensor-time silence before sensor_stale"}


def _spec(name: str, default, source: str = "", **limits) -> ParamSpec:
    group, key = name.split(".", 1)
    return ParamSpec(name, default, f"{_WHERE[group]}: {key} (see config/contact_detector.yaml)",
                     source=source, **limits)


def _dominance_rule(v: float) -> None:
    if 0.0 < v <= 1.0:
        raise ConfigError(f"parameter 'truth_table.dominance_ratio' must be 0 (off) or > 1, "
                          f"got {v!r}")


_POS = {"lo": 0.0, "lo_open": True, "hi": np.inf}  # finite, > 0
_NONNEG = {"lo": 0.0, "hi": np.inf}  # finite, >= 0
_RATIO = {"lo": 0.0, "lo_open": True, "hi": 1.0}  # (0, 1]
# The detector's parameters: the one table (the node declares them under these dotted names;
# config/contact_detector.yaml documents them with their citations, test/test_param_schema.py
# holds the file to this table).
DETECTOR_PARAMS = ParamSchema("contact_detector", (
    _spec("piezo.snr_threshold", 7.0, "no thesis value; from the noise statistics "
          "(config/contact_detector.yaml)", **_POS),
    _spec("piezo.baseline_cutoff_hz", 0.1, "§2.2", **_POS),
    _spec("piezo.signal_cutoff_hz", 500.0, "§2.2", **_POS),
    _spec("piezo.release_ratio", 0.5, **_RATIO),
    _spec("piezo.baseline_mode", "literal", "§2.2 literal", choices=BASELINE_MODES),
    _spec("piezo.latch_timeout_s", 0.0, **_NONNEG),
    _spec("truth_table.window_s", 0.02, "§2.3 onsets within 20 ms", lo=0.0, hi=1.0),
    _spec("truth_table.same_finger_sharp", True),
    _spec("truth_table.dominance_ratio", 0.0, rule=_dominance_rule, rule_text="0 (off) or > 1",
          **_NONNEG),
    _spec("truth_table.ambiguous_hold_s", 0.5, **_NONNEG),
    _spec("tactile.threshold_n", 0.04, "§5.4.1 approximately 40 mN", **_POS),
    _spec("tactile.release_ratio", 0.5, **_RATIO),
    _spec("tactile.drift_tau_s", 5.0, "no thesis value", **_POS),
    _spec("tactile.newton_per_pa", 0.01 / 150.0, "§5.3 0.01 N per 0.15 kPa", **_POS),
    _spec("deflection.angle_threshold_rad", 0.05, "§4.2; no thesis value", lo=0.0,
          lo_open=True, hi=np.pi),
    _spec("deflection.accel_threshold_rad_s2", 100.0, "§4.2 Fig. 4.1b; no thesis value", **_POS),
    _spec("deflection.settle_s", 0.05, **_POS),
    _spec("deflection.release_ratio", 0.7, **_RATIO),
    _spec("deflection.use_accel_threshold", True),
    _spec("deflection.snap_velocity_rad_s", 1.0, **_POS),
    _spec("stale.piezo_timeout_s", 0.05, "1 kHz in 10 ms batches", **_POS),
    _spec("stale.taxels_timeout_s", 0.1, "100 Hz", **_POS),
    _spec("stale.encoders_timeout_s", 0.05, "200 Hz", **_POS),
    _spec("stale.servos_timeout_s", 0.25, "20 Hz", **_POS),
    _spec("stale.flexure_timeout_s", 0.05, **_POS),
))
# Views of the table for existing callers: the defaults, and the numeric parameters as
# (lower bound, inclusive?, upper bound) (what SetThreshold accepts).
DEFAULT_PARAMS: dict[str, float | bool | str] = DETECTOR_PARAMS.defaults()
PARAM_LIMITS: dict[str, tuple[float, bool, float]] = {
    s.name: (s.lo, not s.lo_open, s.hi) for s in DETECTOR_PARAMS if s.type == "float"}

# (times [n], names, deflection [n, len(names)]) of compliant joints, keyed by finger name
DeflectionSource = Callable[[SensorBatch], tuple[np.ndarray, tuple[str, ...], np.ndarray]]


def flatten_ros_params(doc: Mapping, node: str = "contact_detector") -> dict:
    """{"<node>": {"ros__parameters": {nested}}} (or a plain nested dict) -> dotted flat dict."""
    return param_schema.flatten_ros_params(doc, node)


def validate_param(name: str, value) -> float | bool | str:
    """Checked, typed value for parameter `name`; ConfigError on anything bad."""
    if name not in DETECTOR_PARAMS:
        raise ConfigError(f"unknown contact detector parameter {name!r}")
    return DETECTOR_PARAMS.validate(name, value)


@dataclass
class LinkContactState:
    name: str
    in_contact: bool = False
    sources: frozenset[str] = frozenset()
    event: str | None = None  # "onset" | "removal" | None
    location_along_link: float = float("nan")  # m from the link's proximal end
    force_n: float = float("nan")
    piezo_snr: float = float("nan")
    deflection_rad: float = float("nan")


@dataclass
class HandContactState:
    tick: int
    t: float
    links: dict[str, LinkContactState]
    error_state: str = "none"  # "none" | "ambiguous" | "sensor_stale"
    error_detail: str = ""
    stale_inputs: tuple[str, ...] = ()
    verdict: Verdict | None = None  # truth-table verdict closed in this update, if any

    def in_contact(self) -> list[str]:
        return [n for n, s in self.links.items() if s.in_contact]


@dataclass
class _Streams:
    expected: tuple[str, ...]
    timeouts: dict[str, float]
    last: dict[str, float] = field(default_factory=dict)


def expected_streams(hand: HandInfo) -> tuple[str, ...]:
    """The sensor streams (STREAM_TOPICS keys) this hand must deliver; a silent one is stale."""
    exp = []
    if any(lk.piezo_pad for lk in hand.links):
        exp.append("piezo")
    if any(lk.taxels for lk in hand.links):
        exp.append("taxels")
    if hand.encoder_joints:
        exp.append("encoders")
    if hand.actuator_mode == "position" and hand.actuators:
        exp.append("servos")
    if hand.flexure_joints:
        exp.append("flexure")
    return tuple(exp)


class HandContactDetector:
    """Fuses the hand's contact sensors into per-link contact state (see module doc)."""

    def __init__(self, hand: HandInfo, params: Mapping | None = None,
                 deflection_source: DeflectionSource | None = None) -> None:
        self.hand = hand
        merged = dict(DEFAULT_PARAMS)
        flat = flatten_ros_params(params or {})
        if "tactile.newton_per_pa" not in flat and "taxel_newton_per_pa" in hand.params:
            flat["tactile.newton_per_pa"] = hand.params["taxel_newton_per_pa"]
        for k, v in flat.items():
            merged[k] = validate_param(k, v)
        self._params = merged
        self._links = [lk.name for lk in hand.links]
        self._pads = {lk.piezo_pad: lk.name for lk in hand.links if lk.piezo_pad}
        self._piezo: PiezoContactDetector | None = None
        self._latch: dict[str, float] = {}  # pad -> time latched (sensor time)
        self._table = ContactTruthTable(hand)
        self._window = OnsetWindow(self._table)
        self._ambiguous_until = -np.inf
        self._ambiguous_detail = ""
        self._tactile = None
        if any(lk.taxels for lk in hand.links):
            self._tactile = TactileContactDetector(hand, float(merged["tactile.newton_per_pa"]))
        self._defl_source = deflection_source
        self._ihy: IhyDeflectionEstimator | None = None
        if deflection_source is None and IhyDeflectionEstimator.applies_to(hand):
            self._ihy = IhyDeflectionEstimator(hand)
        defl_joints = self._ihy.fingers if self._ihy is not None else tuple(hand.fingers)
        self._deflection = None
        if self._ihy or deflection_source is not None:
            self._deflection = DeflectionContactDetector(defl_joints)
        self._prev_contact = dict.fromkeys(self._links, False)
        self._streams = _Streams(self._expected_streams(), {})
        self._t0: float | None = None
        self._apply_params()

    # -- construction helpers --------------------------------------------------------------
    def _expected_streams(self) -> tuple[str, ...]:
        return expected_streams(self.hand)

    def _apply_params(self) -> None:
        p = self._params
        if self._piezo is not None:
            for k in ("snr_threshold", "baseline_cutoff_hz", "signal_cutoff_hz", "release_ratio"):
                self._piezo.set_param(k, p[f"piezo.{k}"])
            self._piezo.set_baseline_mode(str(p["piezo.baseline_mode"]))
        if self._tactile is not None:
            for k in ("threshold_n", "release_ratio", "drift_tau_s", "newton_per_pa"):
                self._tactile.set_param(k, p[f"tactile.{k}"])
        if self._deflection is not None:
            for k in ("angle_threshold_rad", "accel_threshold_rad_s2", "settle_s",
                      "release_ratio", "snap_velocity_rad_s"):
                self._deflection.set_param(k, p[f"deflection.{k}"])
            self._deflection.use_accel_threshold = bool(p["deflection.use_accel_threshold"])
        self._table.same_finger_sharp = bool(p["truth_table.same_finger_sharp"])
        self._table.dominance_ratio = float(p["truth_table.dominance_ratio"])
        self._window.window_s = float(p["truth_table.window_s"])
        self._streams.timeouts = {s: float(p[f"stale.{s}_timeout_s"]) for s in STREAM_TOPICS}

    # -- parameters ----------------------------------------------------------------------
    def get_params(self) -> dict:
        return dict(self._params)

    def set_param(self, name: str, value) -> None:
        """Set any parameter; ConfigError and nothing changed on a bad name or value."""
        v = validate_param(name, value)
        old = self._params[name]
        self._params[name] = v
        try:
            self._apply_params()
        except ConfigError:
            self._params[name] = old
            self._apply_params()
            raise

    def set_threshold(self, name: str, value: float) -> None:
        """Set a numeric threshold/cutoff/timeout (the SetThreshold service)."""
        if name not in PARAM_LIMITS:
            raise ConfigError(f"{name!r} is not a numeric contact detector parameter")
        self.set_param(name, value)

    def zero_tactile(self) -> None:
        """Re-take the taxel baselines from the next batch (tare)."""
        if self._tactile is not None:
            self._tactile.zero()

    # -- update --------------------------------------------------------------------------
    def update(self, batch: SensorBatch) -> HandContactState:
        t = float(batch.t)
        if self._t0 is None:
            self._t0 = t
        links = {n: LinkContactState(n) for n in self._links}
        sources: dict[str, set[str]] = {n: set() for n in self._links}
        events: dict[str, str | None] = dict.fromkeys(self._links)
        verdict = self._update_piezo(batch, t, links, sources, events)
        tactile = self._update_tactile(batch, links, sources)
        self._update_deflection(batch, links, sources, tactile)
        for name, st in links.items():
            st.sources = frozenset(sources[name])
            st.in_contact = bool(sources[name])
            ev = events[name]
            if ev is None and st.in_contact != self._prev_contact[name]:
                ev = "onset" if st.in_contact else "removal"
            st.event = ev
            self._prev_contact[name] = st.in_contact
        stale = self._stale(t)
        state = HandContactState(batch.tick, t, links, verdict=verdict)
        if stale:
            state.error_state = "sensor_stale"
            state.stale_inputs = tuple(STREAM_TOPICS[s] for s in stale)
            state.error_detail = "no data for " + ", ".join(
                f"{STREAM_TOPICS[s]} ({t - self._streams.last.get(s, self._t0):.3f} s)"
                for s in stale)
        elif t <= self._ambiguous_until:
            state.error_state = "ambiguous"
            state.error_detail = self._ambiguous_detail
        return state

    def _seen(self, stream: str, t_last: float) -> None:
        prev = self._streams.last.get(stream, -np.inf)
        self._streams.last[stream] = max(prev, float(t_last))

    def _stale(self, t: float) -> list[str]:
        out = []
        for s in self._streams.expected:
            last = self._streams.last.get(s, self._t0)
            if t - last > self._streams.timeouts[s]:
                out.append(s)
        return out

    def _update_piezo(self, batch, t, links, sources, events) -> Verdict | None:
        pb = batch.piezo
        if self._pads and pb is not None and pb.n_samples > 0:
            if self._piezo is None:
                self._piezo = PiezoContactDetector(tuple(self._pads))
                self._apply_params()
            res = self._piezo.process(pb)
            self._seen("piezo", pb.t_first + pb.period * (pb.n_samples - 1))
            for i, pad in enumerate(res.pad_names):
                link = self._pads[pad]
                links[link].piezo_snr = float(res.snr_peak[i])
                if res.onset[i]:
                    self._latch[pad] = float(res.event_time[i])
                    events[link] = "onset"
                    self._window.add(pad, float(res.event_time[i]), float(res.snr_peak[i]))
                if res.removal[i]:
                    self._latch.pop(pad, None)
                    if events[link] is None:
                        events[link] = "removal"
        verdict = self._window.poll(t)
        if verdict is not None:
            self._apply_verdict(verdict, t)
        timeout = float(self._params["piezo.latch_timeout_s"])
        for pad, t_set in list(self._latch.items()):
            if timeout > 0 and t - t_set > timeout:
                del self._latch[pad]
            else:
                sources[self._pads[pad]].add("piezo")
        return verdict

    def _apply_verdict(self, verdict: Verdict, t: float) -> None:
        if verdict.kind == "ambiguous":
            self._ambiguous_until = t + float(self._params["truth_table.ambiguous_hold_s"])
            self._ambiguous_detail = ("§2.3 truth table: indeterminate contact over pads "
                                      + ", ".join(verdict.pads))
        elif verdict.kind == "sharp" and len(verdict.pads) > 1:
            for pad in verdict.pads:  # ringing pads of the same finger: not contacts
                if self._pads[pad] != verdict.link:
                    self._latch.pop(pad, None)

    def _update_tactile(self, batch, links, sources) -> dict:
        if self._tactile is None:
            return {}
        tb = batch.taxels
        if tb is None or tb.n_samples == 0:
            out = self._tactile.state()  # no new sample this tick: keep the last state
        else:
            out = self._tactile.process(tb)
            self._seen("taxels", tb.t_first + tb.period * (tb.n_samples - 1))
        for name, st in out.items():
            if st.in_contact:
                sources[name].add("tactile")
                links[name].location_along_link = st.location_along_link
                links[name].force_n = st.force_n
        return out

    def _update_deflection(self, batch, links, sources, tactile) -> None:
        if batch.encoders:
            self._seen("encoders", max(s.t for s in batch.encoders))
        if batch.servos:
            self._seen("servos", max(s.t for s in batch.servos))
        if batch.flexure is not None and batch.flexure.n_samples > 0:
            fb = batch.flexure
            self._seen("flexure", fb.t_first + fb.period * (fb.n_samples - 1))
        if self._deflection is None:
            return
        if self._ihy is not None:
            times, names, defl = self._ihy.deflections(batch)
        else:
            times, names, defl = self._defl_source(batch)
            defl = np.asarray(defl, dtype=float).reshape(len(times), len(names))
            order = [names.index(j) for j in self._deflection.joint_names]
            defl = defl[:, order]
        # no new sample this tick: keep the last state
        st = self._deflection.process(times, defl) if len(times) else self._deflection.state()
        for i, finger in enumerate(self._deflection.joint_names):
            link = self._attribute(finger, tactile)
            if link is None:
                continue
            links[link].deflection_rad = float(st.deflection_rad[i])
            if st.in_contact[i]:
                sources[link].add("deflection")

    def _attribute(self, finger: str, tactile: Mapping) -> str | None:
        fl = [lk for lk in self.hand.links if lk.finger == finger]
        distal = next((lk.name for lk in fl if lk.index == 1), None)
        prox = next((lk.name for lk in fl if lk.index == 0), None)
        d_on = distal in tactile and tactile[distal].in_contact
        p_on = prox in tactile and tactile[prox].in_contact
        if p_on and not d_on:
            return prox
        return distal or prox

    def deflection_force(self, link: str, location_along_link: float) -> float:
        """Contact force (N) implied by the current deflection for a contact at a given place
        on a link (§4.2 J^T F = K Δθ on the i-HY tendon model); NaN if not available."""
        lk = self.hand.link(link)
        if self._ihy is None or lk.finger not in self._ihy.fingers or self._deflection is None:
            return float("nan")
        d = float(self._deflection.deflection[self._deflection.joint_names.index(lk.finger)])
        return self._ihy.contact_force(lk.finger, d, lk.index, location_along_link)
