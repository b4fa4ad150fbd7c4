"""HandContactDetector: fused piezo + taxels + deflection on a toy 2-finger i-HY-like hand."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from grasp_nodes.core.contact_fusion import (
    DEFAULT_PARAMS,
    HandContactDetector,
    flatten_ros_params,
)
from grasp_nodes.core.contact_truth_table import ContactTruthTable
from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.hand_port import HandInfo, JointSample, LinkInfo, SampleBatch, SensorBatch
from sim_bridge.sensors.barometer import BarometerTaxelModel
from sim_bridge.sensors.piezo_film import PiezoFilmModel

pytestmark = pytest.mark.unit
TICK = 0.01
IHY = {"r_spool_m": 0.01, "r_prox_m": 0.008, "r_dist_m": 0.005, "k_prox_nm_per_rad": 0.1,
       "k_dist_nm_per_rad": 0.3}
L_PROX, L_DIST = 0.05, 0.04


def toy_hand(piezo=True, taxels=True):
    links = []
    for f in ("f0", "f1"):
        links.append(LinkInfo(f"{f}_proximal", f, 0, L_PROX, f"{f}_proximal" if piezo else None,
                              tuple(f"{f}_proximal_{i}" for i in range(5)) if taxels else (),
                              tuple(0.005 + 0.01 * i for i in range(5)) if taxels else ()))
        links.append(LinkInfo(f"{f}_distal", f, 1, L_DIST, f"{f}_distal" if piezo else None,
                              tuple(f"{f}_distal_{i}" for i in range(3)) if taxels else (),
                              # distal taxels on the fingertip half: the flexure region is blind
                              tuple(0.02 + 0.01 * i for i in range(2 + 1)) if taxels else ()))
    links.append(LinkInfo("palm", "", -1, 0.05))
    return HandInfo("toy", ("f0", "f1"), tuple(links), ("f0", "f1"), "position",
                    encoder_joints=("f0_prox", "f1_prox"), params=dict(IHY))


def finger_statics(servo_rad, force=0.0, x=0.0, link=1):
    """Quasi-static i-HY finger with the servo holding tendon travel s, a normal force on a
    link at x (pushing the finger open): returns (θp, θd). Solves the torque balances with the
    inextensible tendon (the physics the detector's model inverts)."""
    s = IHY["r_spool_m"] * servo_rad
    rp, rd, kp, kd = IHY["r_prox_m"], IHY["r_dist_m"], IHY["k_prox_nm_per_rad"], \
        IHY["k_dist_nm_per_rad"]
    td = 0.0
    for _ in range(50):
        hp = x if link == 0 else x + L_PROX * np.cos(td)
        hd = 0.0 if link == 0 else x
        # unknowns θp, θd, T:  T rp - kp θp = F hp ; T rd - kd θd = F hd ; rp θp + rd θd = s
        a = np.array([[-kp, 0.0, rp], [0.0, -kd, rd], [rp, rd, 0.0]])
        tp, td, tension = np.linalg.solve(a, [force * hp, force * hd, s])
        if tension < 0:  # tendons only pull: slack, springs at rest
            return 0.0, 0.0
    return tp, td


class ToySim:
    """Produces SensorBatches: piezo 1 kHz, taxels 100 Hz, encoders 200 Hz, servos 20 Hz."""

    def __init__(self, hand, seed=0):
        self.hand = hand
        rng = np.random.default_rng(seed)
        self.pads = [lk.piezo_pad for lk in hand.links if lk.piezo_pad]
        self.pad_link = {lk.piezo_pad: lk.name for lk in hand.links if lk.piezo_pad}
        self.piezo = PiezoFilmModel(self.pads, rng=rng)
        taxels = [(t, lk.name, p) for lk in hand.links
                  for t, p in zip(lk.taxels, lk.taxel_positions_m, strict=True)]
        self.baro = BarometerTaxelModel(taxels, rng=rng) if taxels else None
        self.tick = 0
        self.enc_q = 2 * np.pi / 2**14  # 14-bit encoders (§6.3)
        self.servo_q = np.radians(0.3)  # servo encoders 0.3° (§6.3)

    def step(self, contacts=lambda t: {}, fingers=lambda t: {}, drop=()):
        t0 = self.tick * TICK
        batch = SensorBatch(tick=self.tick, t=t0 + TICK)
        ts = t0 + 0.001 * np.arange(1, 11)
        if self.pads and "piezo" not in drop:
            f = np.array([[sum(c[1] for c in contacts(t).get(self.pad_link[p], []))
                           for p in self.pads] for t in ts])
            batch.piezo = SampleBatch(tuple(self.pads), ts[0], 0.001, self.piezo.sample_batch(f))
        if self.baro is not None and "taxels" not in drop:
            p = self.baro.sample(contacts(t0 + TICK))
            batch.taxels = SampleBatch(self.baro.taxel_names, t0 + TICK, TICK, p[None, :])
        state = {f: fingers(t0 + TICK).get(f, (0.0, 0.0, 0.0)) for f in self.hand.fingers}
        if "encoders" not in drop:
            for t in (t0 + 0.005, t0 + TICK):
                st = {f: fingers(t).get(f, (0.0, 0.0, 0.0)) for f in self.hand.fingers}
                pos = [np.round(st[f][1] / self.enc_q) * self.enc_q for f in self.hand.fingers]
                batch.encoders.append(JointSample(("f0_prox", "f1_prox"), t, np.array(pos)))
        if self.tick % 5 == 0 and "servos" not in drop:
            pos = [np.round(state[f][0] / self.servo_q) * self.servo_q for f in self.hand.fingers]
            batch.servos.append(JointSample(("f0", "f1"), t0 + TICK, np.array(pos)))
        self.tick += 1
        return batch


def run(det, sim, seconds, **kw):
    return [det.update(sim.step(**kw)) for _ in range(round(seconds / TICK))]


def hit(links, t_on, force=0.6, rise=0.002, pos=0.03):
    """Fast contact on several links at t_on (rise in 2 ms)."""
    return lambda t: {n: [(pos, force * float(np.clip((t - t_on) / rise, 0, 1)))]
                      for n in links if t >= t_on}


def test_yaml_matches_defaults():
    """The file's one section (`/**/contact_detector`: any namespace) holds every detector
    parameter at its default; the rest of the section is the node's (test_param_schema)."""
    with open(Path(__file__).resolve().parents[2] / "config" / "contact_detector.yaml") as fh:
        doc = yaml.safe_load(fh)
    assert list(doc) == ["/**/contact_detector"]
    flat = flatten_ros_params(doc, "/**/contact_detector")
    assert {k: v for k, v in flat.items() if k in DEFAULT_PARAMS} == DEFAULT_PARAMS


def test_sharp_single_link_vs_broad_multi_link():
    hand = toy_hand(taxels=False)
    sim, det = ToySim(hand, 1), HandContactDetector(hand)
    run(det, sim, 1.0)
    states = run(det, sim, 0.5, contacts=hit(["f0_distal"], 1.2))
    verdicts = [s.verdict for s in states if s.verdict is not None]
    assert [(v.kind, v.link) for v in verdicts] == [("sharp", "f0_distal")]
    assert all(s.error_state == "none" for s in states)
    assert states[-1].in_contact() == ["f0_distal"]
    onset = [s for s in states if s.links["f0_distal"].event == "onset"]
    assert len(onset) == 1 and onset[0].t == pytest.approx(1.21, abs=0.011)

    sim, det = ToySim(hand, 2), HandContactDetector(hand)
    run(det, sim, 1.0)
    states = run(det, sim, 0.5, contacts=hit(["f0_distal", "f1_distal", "f1_proximal"], 1.2))
    verdicts = [s.verdict for s in states if s.verdict is not None]
    print("broad contact verdicts:", verdicts)
    assert [v.kind for v in verdicts] == ["ambiguous"]
    err = [s for s in states if s.error_state == "ambiguous"]
    assert err and "f1_distal" in err[0].error_detail


def test_same_finger_ringing_is_sharp_on_the_strong_pad():
    hand = toy_hand(taxels=False)
    sim, det = ToySim(hand, 3), HandContactDetector(hand)
    run(det, sim, 1.0)
    strong = hit(["f0_distal"], 1.2, force=1.0)
    ring = hit(["f0_proximal"], 1.203, force=0.2)
    states = run(det, sim, 0.3, contacts=lambda t: {**strong(t), **ring(t)})
    v = next(s.verdict for s in states if s.verdict is not None)
    assert (v.kind, v.link, v.rule) == ("sharp", "f0_distal", "same_finger")
    assert states[-1].in_contact() == ["f0_distal"]  # the ringing pad's latch was cleared
    table = ContactTruthTable(hand, dominance_ratio=3.0)
    assert table.classify({"f0_distal": 30.0, "f1_distal": 8.0}).kind == "sharp"
    assert table.classify({"f0_distal": 30.0, "f1_distal": 12.0}).kind == "ambiguous"
    assert table.classify({}).kind == "none"
    with pytest.raises(ConfigError):
        table.classify({"no_such_pad": 9.0})


def test_contact_and_release_events_and_held_load():
    hand = toy_hand()
    sim, det = ToySim(hand, 4), HandContactDetector(hand)
    run(det, sim, 1.0)
    press = hit(["f1_proximal"], 1.1, force=0.5, pos=0.025)
    held = run(det, sim, 1.0, contacts=press)
    s = held[-1].links["f1_proximal"]
    print(f"held: sources {sorted(s.sources)}, location {s.location_along_link * 1e3:.1f} mm,"
          f" force {s.force_n:.3f} N, piezo snr {s.piezo_snr:.1f}")
    assert s.in_contact and s.sources == {"piezo", "tactile"}
    assert s.location_along_link == pytest.approx(0.025, abs=0.002)
    assert s.force_n == pytest.approx(0.5, rel=0.25)
    released = run(det, sim, 0.5)
    events = [st.links["f1_proximal"].event for st in held + released]
    assert events.count("onset") == 1 and events.count("removal") == 1
    assert released[-1].in_contact() == []


def test_slow_soft_press_missed_by_piezo_caught_by_taxels_and_deflection():
    hand = toy_hand()
    sim, det = ToySim(hand, 5), HandContactDetector(hand)
    run(det, sim, 1.0)
    servo = 1.2  # the servo holds the finger partly closed
    x = 0.03
    def force(t):
        return 1.0 * float(np.clip((t - 1.6) / 2.0, 0, 1))  # 1 N over 2 s: slow (§2.6)
    def contacts(t):
        return {"f0_distal": [(x, force(t))]}
    def fingers(t):
        return {"f0": (servo, *finger_statics(servo, force(t), x)),
                "f1": (servo, *finger_statics(servo))}
    run(det, sim, 0.5, fingers=lambda t: {"f0": (servo, *finger_statics(servo)),
                                          "f1": (servo, *finger_statics(servo))})
    states = run(det, sim, 2.6, contacts=contacts, fingers=fingers)
    d = states[-1].links["f0_distal"]
    peak_snr = max(s.links["f0_distal"].piezo_snr for s in states)
    print(f"slow press: piezo peak snr {peak_snr:.1f} (threshold 7), sources {sorted(d.sources)},"
          f" deflection {d.deflection_rad:.3f} rad, tactile force {d.force_n:.3f} N,"
          f" deflection force {det.deflection_force('f0_distal', x):.3f} N (true 1.0)")
    assert not any("piezo" in s.links["f0_distal"].sources for s in states)
    assert d.sources == {"tactile", "deflection"}
    assert d.force_n == pytest.approx(1.0, rel=0.25)
    assert det.deflection_force("f0_distal", x) == pytest.approx(1.0, rel=0.15)
    assert states[-1].in_contact() == ["f0_distal"]


def test_deflection_fills_the_flexure_blind_spot():
    hand = toy_hand()
    sim, det = ToySim(hand, 6), HandContactDetector(hand)
    servo = 1.2
    def fingers(t):
        f = 0.8 if t > 0.5 else 0.0
        return {"f0": (servo, *finger_statics(servo, f, 0.004)),  # 4 mm: over the flexure
                "f1": (servo, *finger_statics(servo))}
    states = run(det, sim, 1.0, contacts=lambda t: {"f0_distal": [(0.004, 0.8)]}
                 if t > 0.5 else {}, fingers=fingers)
    d = states[-1].links["f0_distal"]
    print(f"flexure-region contact: sources {sorted(d.sources)}, deflection "
          f"{d.deflection_rad:.3f} rad")
    assert "deflection" in d.sources and "tactile" not in d.sources
    assert not any("deflection" in s.links["f0_distal"].sources for s in states if s.t < 0.5)


def test_noise_only_minutes_through_the_whole_pipeline():
    hand = toy_hand()
    sim, det = ToySim(hand, 7), HandContactDetector(hand)
    minutes = 1.0
    servo = 1.0
    still = {"f0": (servo, *finger_statics(servo)), "f1": (servo, *finger_statics(servo))}
    states = run(det, sim, minutes * 60, fingers=lambda t: still)
    false = sum(bool(s.in_contact()) for s in states)
    rate = false / (minutes * len(hand.links))
    print(f"noise only, {minutes} min, all sensors: {false} ticks in contact "
          f"({rate:.3f} per link-minute)")
    assert false == 0
    assert all(s.error_state == "none" for s in states)


def test_bad_parameter_values_rejected_old_value_kept():
    hand = toy_hand()
    det = HandContactDetector(hand)
    run(det, ToySim(hand, 8), 0.05)
    before = det.get_params()
    for name, bad in [("piezo.snr_threshold", float("nan")), ("tactile.threshold_n", -0.04),
                      ("deflection.angle_threshold_rad", 0.0), ("piezo.release_ratio", 2.0),
                      ("stale.taxels_timeout_s", float("inf")), ("no.such_param", 1.0),
                      ("deflection.use_accel_threshold", 1.0), ("truth_table.dominance_ratio",
                                                                0.5)]:
        with pytest.raises(ConfigError):
            det.set_threshold(name, bad)
    assert det.get_params() == before
    det.set_threshold("tactile.threshold_n", 0.06)
    assert det.get_params()["tactile.threshold_n"] == 0.06
    # the new threshold is live: 50 mN now reads as no contact
    sim = ToySim(hand, 12)
    det2 = HandContactDetector(hand, {"tactile.threshold_n": 0.06})
    run(det2, sim, 0.2)
    st = run(det2, sim, 0.3, contacts=lambda t: {"f0_distal": [(0.03, 0.05)]})
    assert "tactile" not in st[-1].links["f0_distal"].sources
    with pytest.raises(ConfigError):
        HandContactDetector(hand, {"piezo": {"snr_threshold": -3}})
    with pytest.raises(ConfigError):
        det.set_param("piezo.baseline_mode", "sometimes")


def test_silent_stream_reported_as_stale_then_recovers():
    hand = toy_hand()
    sim, det = ToySim(hand, 9), HandContactDetector(hand)
    states = run(det, sim, 0.5)
    assert all(s.error_state == "none" for s in states)
    silent = run(det, sim, 0.3, drop=("taxels",))
    first = next(s for s in silent if s.error_state == "sensor_stale")
    print(f"taxels silent from 0.50 s: stale reported at {first.t:.2f} s: {first.error_detail}")
    assert first.stale_inputs == ("/hand/taxels",)
    assert first.t - 0.5 == pytest.approx(0.11, abs=0.015)
    assert all(s.error_state == "sensor_stale" for s in silent if s.t > first.t)
    back = run(det, sim, 0.05)
    assert back[-1].error_state == "none"
    # a stream that never delivers anything is stale too, not "no contact forever"
    det2 = HandContactDetector(hand)
    sim2 = ToySim(hand, 10)
    never = run(det2, sim2, 0.5, drop=("servos",))
    assert never[-1].error_state == "sensor_stale"
    assert never[-1].stale_inputs == ("/hand/servo_states",)


def test_zero_tactile_tares_a_held_load():
    hand = toy_hand(piezo=False)
    sim, det = ToySim(hand, 11), HandContactDetector(hand)
    load = {"f0_distal": [(0.03, 0.3)]}
    run(det, sim, 0.2)
    states = run(det, sim, 0.5, contacts=lambda t: load)
    assert "tactile" in states[-1].links["f0_distal"].sources
    det.zero_tactile()
    states = run(det, sim, 0.1, contacts=lambda t: load)
    assert "tactile" not in states[-1].links["f0_distal"].sources


def test_flexure_deflection_source_with_snap_back_suppression():
    """SDM-style hand: piezo pads + flexure joints; a calibrated deflection source (here the
    flexure channels carry the deflection directly) feeds the Fig. 4.1 detector."""
    links = (LinkInfo("f0_proximal", "f0", 0, 0.05), LinkInfo("f0_distal", "f0", 1, 0.04))
    hand = HandInfo("sdm_like", ("f0",), links, ("tendon",), "tension",
                    flexure_joints=("f0_dist",), flexure_sensor_type="phototransistor")

    def source(batch):
        fb = batch.flexure
        return fb.times(), ("f0",), fb.data[:, :1]

    det = HandContactDetector(hand, deflection_source=source)
    # deflection pushed by an edge to 0.3 rad, then the finger slips off at 1.1 s and rings
    inertia, stiff = 2e-5, 0.1
    damp = 2 * 0.1 * np.sqrt(stiff * inertia)
    th = om = 0.0
    out = []
    for k in range(20000):  # 2 s at 10 kHz physics, flexure sampled at 1 kHz
        t = k * 1e-4
        om += (-stiff * th - damp * om) / inertia * 1e-4
        th += om * 1e-4
        if 0.5 <= t < 1.1 and th < 0.5 * (t - 0.5):
            th, om = 0.5 * (t - 0.5), 0.5
        if k % 10 == 0:
            out.append(th)
    out = np.array(out)
    states = []
    for tick in range(200):
        fb = SampleBatch(("f0_dist/0",), tick * TICK + 0.001, 0.001,
                         out[tick * 10:(tick + 1) * 10, None])
        states.append(det.update(SensorBatch(tick, (tick + 1) * TICK, flexure=fb)))
    assert any(s.links["f0_distal"].in_contact for s in states if 0.7 < s.t < 1.1)
    assert not any(s.links["f0_distal"].in_contact for s in states if s.t > 1.12)
    assert all(s.error_state == "none" for s in states)


def test_truth_table_side_rules_come_from_the_sdm_geometry():
    """§2.3 table rows 4-5: the stacked fingers of one side (f0+f1) are one side contact."""
    from sim_bridge.hands.base import create_hand

    sdm = create_hand("sdm").info()
    assert sdm.params["finger_sides"] == {"f0": -1, "f1": -1, "f2": 1, "f3": 1}
    table = ContactTruthTable(sdm)
    v = table.classify({"f0_distal": 20.0, "f1_distal": 30.0})
    assert (v.kind, v.link, v.rule) == ("sharp", "f1_distal", "same_side")
    v = table.classify({"f2_proximal": 9.0, "f3_proximal": 8.0, "f0_proximal": 12.0})
    assert (v.kind, v.link, v.rule) == ("sharp", "f0_proximal", "same_segment")
    # different segments of different fingers: a broad contact, whichever side
    assert table.classify({"f0_distal": 20.0, "f1_proximal": 30.0}).kind == "ambiguous"
    assert table.classify({"f0_distal": 20.0, "f2_proximal": 30.0}).kind == "ambiguous"
    off = ContactTruthTable(sdm, same_side_sharp=False, same_segment_sharp=False)
    assert off.classify({"f0_distal": 20.0, "f1_distal": 30.0}).kind == "ambiguous"
    # a hand without finger_sides keeps the finger-only rules (toy hand)
    toy = ContactTruthTable(toy_hand(taxels=False))
    assert toy.classify({"f0_distal": 30.0, "f1_distal": 12.0}).kind == "ambiguous"


# -- i-HY servo load (§6.3) ----------------------------------------------------------------
# The simulated i-HY finger (sim_bridge/hands/ihy_hand.py, config/hands/ihy.yaml): preloaded
# proximal spring on an open stop at q_p = 0, closing stop at 1.75 rad, extensible tendon,
# servo position as spool travel (m) and servo load (N*m) in JointSample.effort.
IHY_SIM = {"r_spool_m": 0.010, "r_prox_m": 0.010, "r_dist_m": 0.006, "k_prox_nm_per_rad": 0.05,
           "k_dist_nm_per_rad": 0.60, "prox_rest_rad": -0.03 / 0.05, "dist_rest_rad": 0.0,
           "k_tendon_n_per_m": 30000.0, "tendon_zero_prox_rad": 0.0, "prox_open_rad": 0.0,
           "proximal_max": 1.75, "servo_position_unit": "m", "prox_length_m": 0.071}
IHY_PRELOAD = 0.03  # N*m
SERVO_RES_M = np.radians(0.3) * IHY_SIM["r_spool_m"]  # 0.3 deg servo encoder (§6.3)
LOAD_RES_NM = 3.7 / 1023.0  # RX-28 load register: 10 bit of the stall torque
ENC_Q = 2 * np.pi / 2**14  # 14-bit proximal encoders (§6.3)


def ihy_sim_hand():
    links = []
    for f in ("f0", "f1"):
        links.append(LinkInfo(f"{f}_proximal", f, 0, IHY_SIM["prox_length_m"]))
        links.append(LinkInfo(f"{f}_distal", f, 1, L_DIST))
    return HandInfo("ihy_toy", ("f0", "f1"), tuple(links), ("f0_tendon", "f1_tendon"),
                    "position", encoder_joints=("f0_prox", "f1_prox"), params=dict(IHY_SIM))


def ihy_statics(s, force=0.0, x=0.0):
    """Static finger at spool travel s with an opening force on the distal link at x from the
    flexure: (q_p, q_d, T). Proximal: T r_p - preload - F h_p = k_p q_p within its stops;
    distal: T r_d - F x = k_d q_d; tendon: T = k_t (s - r_p q_p - r_d q_d) >= 0."""
    from scipy.optimize import brentq

    p = IHY_SIM
    h_p = x + p["prox_length_m"]
    for _ in range(30):  # moment arm about the proximal joint depends on q_d
        def joints(t, h_p=h_p):
            qp = np.clip((p["r_prox_m"] * t - IHY_PRELOAD - force * h_p) / p["k_prox_nm_per_rad"],
                         0.0, p["proximal_max"])
            return qp, (p["r_dist_m"] * t - force * x) / p["k_dist_nm_per_rad"]

        def residual(t, joints=joints):
            qp, qd = joints(t)
            return t - p["k_tendon_n_per_m"] * max(s - p["r_prox_m"] * qp - p["r_dist_m"] * qd,
                                                   0.0)

        t = brentq(residual, 0.0, 1e4, xtol=1e-12) if residual(0.0) < 0 else 0.0
        qp, qd = joints(t)
        h_p = x + p["prox_length_m"] * np.cos(qd)
    return qp, qd, t


def ihy_batches(spool, force=lambda t: 0.0, x=0.03, seconds=1.0, with_load=True):
    """SensorBatches of finger f0 (f1 idle, open): encoders 200 Hz, servos 20 Hz, quantized."""
    out = []
    idle = ihy_statics(0.0)
    for tick in range(round(seconds / TICK)):
        t0 = tick * TICK
        b = SensorBatch(tick=tick, t=t0 + TICK)
        for t in (t0 + 0.005, t0 + TICK):
            qp = ihy_statics(spool(t), force(t), x)[0]
            b.encoders.append(JointSample(("f0_prox", "f1_prox"), t,
                                          np.round(np.array([qp, idle[0]]) / ENC_Q) * ENC_Q))
        if tick % 5 == 0:
            t = t0 + TICK
            tension = ihy_statics(spool(t), force(t), x)[2]
            pos = np.round(np.array([spool(t), 0.0]) / SERVO_RES_M) * SERVO_RES_M
            load = np.round(np.array([tension, idle[2]]) * IHY_SIM["r_spool_m"] / LOAD_RES_NM) \
                * LOAD_RES_NM
            b.servos.append(JointSample(("f0_tendon", "f1_tendon"), t, pos,
                                        load if with_load else None))
        out.append(b)
    return out


def test_ihy_servo_load_sees_a_fingertip_press_on_the_closing_stop():
    """Proximal link on its closing stop (the stop's reaction is unmeasured): with the servo
    load the 2 N fingertip press reads δ = -F x / k_d and is a deflection contact (§4.2); the
    same readings without the load read no deflection (the blind spot of the no-load path)."""
    s, x, f = 0.030, 0.03, 2.0
    def press(t):
        return f * float(np.clip((t - 0.5) / 1.0, 0, 1))  # slow press, 2 N over 1 s
    assert ihy_statics(s, f, x)[0] == IHY_SIM["proximal_max"]
    assert ihy_statics(s)[0] == IHY_SIM["proximal_max"]
    results = {}
    for with_load in (True, False):
        det = HandContactDetector(ihy_sim_hand())
        states = [det.update(b) for b in ihy_batches(lambda t: s, press, x, 2.0, with_load)]
        results[with_load] = (states, det)
    states, det = results[True]
    d = states[-1].links["f0_distal"]
    expect = -f * x / IHY_SIM["k_dist_nm_per_rad"]
    force = det.deflection_force("f0_distal", x)
    print(f"on the closing stop, {f} N at {x * 1e3:.0f} mm: deflection {d.deflection_rad:.4f} rad"
          f" (statics {expect:.4f}), force {force:.3f} N; no load: deflection "
          f"{results[False][0][-1].links['f0_distal'].deflection_rad:.4f} rad")
    assert d.in_contact and d.sources == {"deflection"}
    assert d.deflection_rad == pytest.approx(expect, abs=0.01)
    assert force == pytest.approx(f, rel=0.15)
    assert not any(st.in_contact() for st in states if st.t < 0.5)
    onset = next(st.t for st in states if st.links["f0_distal"].in_contact)
    # onset once |δ| = F x / k_d passes 0.05 rad: F = 1 N, at t = 1.0 s
    assert onset == pytest.approx(1.0, abs=0.15)
    no_load = results[False][0]
    assert not any(st.in_contact() for st in no_load)
    assert abs(no_load[-1].links["f0_distal"].deflection_rad) < 0.01
    assert states[-1].links["f1_distal"].in_contact is False


@pytest.mark.parametrize("with_load", [True, False])
def test_ihy_free_close_over_the_whole_travel_has_no_deflection_contact(with_load):
    """Spool 0 -> 45 mm (the servo's travel) in 3 s, then held: both stops, tendon stretch up
    to several mm; no deflection contact with the load or without."""
    def spool(t):
        return 0.045 * float(np.clip(t / 3.0, 0, 1))
    det = HandContactDetector(ihy_sim_hand())
    worst = 0.0
    for b in ihy_batches(spool, seconds=3.5, with_load=with_load):
        st = det.update(b)
        assert not st.in_contact(), f"false contact at t={st.t:.2f}"
        worst = max(worst, abs(st.links["f0_distal"].deflection_rad))
    assert ihy_statics(0.045)[0] == IHY_SIM["proximal_max"]
    print(f"free close ({'load' if with_load else 'no load'}): max |deflection| {worst:.4f} rad"
          f" (threshold 0.05)")
    assert worst < 0.05


def test_ihy_off_the_stops_the_spring_reading_is_used_and_gives_the_force():
    """Fingertip press with the proximal link between its stops: the spring balance gives the
    tension at the encoder rate, so the reading is the same with or without the load, and the
    J^T F = K Δθ force (§4.2) returns F. On the closing stop (test above) the load-known
    statics give F."""
    s, x, f = 0.012, 0.03, 3.0
    qp = ihy_statics(s, f, x)[0]
    assert 0.0 < qp < IHY_SIM["proximal_max"]
    out = {}
    for with_load in (True, False):
        det = HandContactDetector(ihy_sim_hand())
        states = [det.update(b) for b in ihy_batches(lambda t: s, lambda t: f * min(t, 1.0), x,
                                                     1.5, with_load)]
        out[with_load] = (states[-1].links["f0_distal"], det.deflection_force("f0_distal", x))
    (d_l, f_l), (d_n, f_n) = out[True], out[False]
    print(f"off the stops, {f} N at {x * 1e3:.0f} mm: load: deflection {d_l.deflection_rad:.4f}"
          f" rad, force {f_l:.3f} N; no load: deflection {d_n.deflection_rad:.4f} rad, "
          f"force {f_n:.3f} N")
    assert d_l.in_contact and d_n.in_contact
    assert d_l.deflection_rad == d_n.deflection_rad
    assert f_l == pytest.approx(f, rel=0.1)
    assert f_n == pytest.approx(f, rel=0.1)
