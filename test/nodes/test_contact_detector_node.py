"""contact_detector node: lockstep onsets, parameters, services, staleness, bad messages.

The node runs as its own process (launch API), fed by a publisher in this process that plays
the simulator's part: per tick a PiezoArray (1 kHz, 10-sample batch) and/or TaxelArray, then
/sim/tick with the message counts. Piezo noise and transients use the §2.2 figures (1.38 V/N,
0.015 N RMS noise); the taxel load uses §5.3/§5.4.1 (0.01 N per 0.15 kPa count, 40 mN threshold).
"""

from __future__ import annotations

import math
import time

import launch_fixtures
import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from grasp_interfaces.msg import (
    ContactState,
    FlexureSignals,
    LinkContact,
    PiezoArray,
    SimTick,
    TaxelArray,
)
from grasp_interfaces.srv import SetThreshold
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from grasp_nodes.core.contact_fusion import HandContactState, LinkContactState
from grasp_nodes.core.hand_port import HandInfo, JointSample, LinkInfo, SampleBatch
from grasp_nodes.launch import GraphSpec, NodeSpec
from grasp_nodes.nodes.contact_msgs import contact_state_msg, sources_from_mask
from grasp_nodes.ros_conversions import (
    flexure_msg,
    joint_state_msg,
    piezo_msg,
    taxel_msg,
    to_time,
)
from sim_bridge.hands.base import create_hand

ros_domain = launch_fixtures.ros_domain
ros_probe = launch_fixtures.ros_probe
start_graph = launch_fixtures.start_graph

CONFIG = launch_fixtures.TEST_DIR.parent / "config" / "contact_detector.yaml"
NODE = "/contact_detector"
PERIOD = 0.01  # control tick (docs/design.md)
PIEZO_V_PER_N = 1.38  # §2.2
PIEZO_NOISE_V = 0.015 * PIEZO_V_PER_N  # §2.2: 0.015 N RMS
NEWTON_PER_PA = 0.01 / 150.0  # §5.3: 0.01 N per 0.15 kPa count
SDM = create_hand("sdm").info()
IHY = create_hand("ihy").info()
PADS = tuple(lk.piezo_pad for lk in SDM.links if lk.piezo_pad)
TAXELS = tuple(t for lk in IHY.links for t in lk.taxels)


def detector_graph(**params) -> GraphSpec:
    params.setdefault("hand", "sdm")  # the tests feed the SDM hand's pads unless they switch
    return GraphSpec(nodes=(NodeSpec(
        "contact_detector", "grasp_nodes.nodes.contact_detector_node:main",
        param_files=(CONFIG,), parameters=params,
        wait_topics=("/contacts", "/diagnostics"),
        wait_services=("~/zero_tactile", "~/set_threshold")),))


class Feed:
    """The simulator's side: publishes one tick's sensor messages, then /sim/tick."""

    def __init__(self, probe, seed: int = 0, sim_tick: bool = True) -> None:
        self.probe = probe
        node = probe.node
        qos = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
        self.piezo = node.create_publisher(PiezoArray, "/hand/piezo", qos)
        self.taxels = node.create_publisher(TaxelArray, "/hand/taxels", qos)
        self.tick_pub = node.create_publisher(SimTick, "/sim/tick", qos)
        self.encoders = node.create_publisher(JointState, "/hand/joint_states", qos)
        self.servos = node.create_publisher(JointState, "/hand/servo_states", qos)
        self.flexure = node.create_publisher(FlexureSignals, "/hand/flexure", qos)
        self.contacts: list[ContactState] = []
        self.diagnostics: list[DiagnosticArray] = []
        node.create_subscription(ContactState, "/contacts", self.contacts.append, 500)
        node.create_subscription(DiagnosticArray, "/diagnostics", self.diagnostics.append, 50)
        self.rng = np.random.default_rng(seed)
        pubs = [self.piezo, self.taxels, self.encoders, self.servos]
        pubs += [self.tick_pub] if sim_tick else []
        assert probe.spin_until(lambda: all(p.get_subscription_count() > 0 for p in pubs),
            10.0), "contact_detector did not subscribe the sensor topics"
        probe.spin_until(lambda: False, 0.3)  # let the reverse (/contacts) match settle

    def noise(self) -> np.ndarray:
        return self.rng.normal(0.0, PIEZO_NOISE_V, (10, len(PADS)))

    def tick(self, k: int, piezo: np.ndarray | None = None, taxels: np.ndarray | None = None,
             announce: dict[str, int] | None = None, ihy_joints: bool = False) -> None:
        """Tick k covers sim time (k*PERIOD, (k+1)*PERIOD]; `ihy_joints`: the i-HY's resting
        proximal encoders (200 Hz) and servos (20 Hz, docs/design.md) too."""
        # a finger resting on its open stop (prox_open_rad), slack tendon: no deflection
        t_end = (k + 1) * PERIOD
        counts = {}
        if ihy_joints:
            for t in (t_end - 0.005, t_end):
                self.encoders.publish(joint_state_msg(JointSample(
                    IHY.encoder_joints, t, np.full(3, IHY.params["prox_open_rad"]))))
            counts["/hand/joint_states"] = 2
            if k % 5 == 4:
                self.servos.publish(joint_state_msg(JointSample(
                    IHY.actuators, t_end, np.zeros(3), np.zeros(3))))
                counts["/hand/servo_states"] = 1
        hand = IHY if ihy_joints else SDM
        if hand.flexure_joints:  # both hands carry flexure joint-angle sensors (ch. 3)
            per_joint = 8 if hand.flexure_sensor_type == "fibre" else 4
            names = tuple(f"{j}/{c}" for j in hand.flexure_joints for c in range(per_joint))
            volts = SampleBatch(names, t_end, PERIOD, np.full((1, len(names)), 1.0))
            self.flexure.publish(flexure_msg(volts, hand.flexure_sensor_type))
            counts["/hand/flexure"] = 1
        if piezo is not None:
            self.piezo.publish(piezo_msg(SampleBatch(PADS, k * PERIOD + 1e-3, 1e-3, piezo)))
            counts["/hand/piezo"] = 1
        if taxels is not None:
            batch = SampleBatch(TAXELS, t_end, PERIOD, taxels.reshape(1, -1))
            self.taxels.publish(taxel_msg(batch, IHY, NEWTON_PER_PA))
            counts["/hand/taxels"] = 1
        counts.update(announce or {})
        msg = SimTick(tick=k, sim_time_s=t_end, period_s=PERIOD, lockstep=False,
                      topics=list(counts), message_counts=list(counts.values()))
        msg.header.stamp = to_time(t_end)
        self.tick_pub.publish(msg)
        self.probe.executor.spin_once(timeout_sec=0.002)

    def wait_tick(self, k: int, timeout: float = 15.0) -> ContactState:
        assert self.probe.spin_until(lambda: any(m.tick >= k for m in self.contacts), timeout), \
            f"no /contacts for tick {k}; got ticks {[m.tick for m in self.contacts][-5:]}"
        return next(m for m in self.contacts if m.tick >= k)

    def by_tick(self) -> dict[int, ContactState]:
        return {m.tick: m for m in self.contacts}

    def run_noise(self, ticks: range, onset_at: dict[int, str] | None = None,
                  amplitude_n: float = 0.2) -> None:
        """Noise on every pad; at tick k, a loading transient (negative, Fig. 2.2) on a pad."""
        for k in ticks:
            data = self.noise()
            pad = (onset_at or {}).get(k)
            if pad is not None:
                data[3:, PADS.index(pad)] -= amplitude_n * PIEZO_V_PER_N * np.exp(
                    -np.arange(7) / 3.0)
            self.tick(k, piezo=data)


def link(msg: ContactState, name: str) -> LinkContact:
    return next(lk for lk in msg.links if lk.link_name == name)


def onsets(msgs) -> list[tuple[int, str]]:
    return [(m.tick, lk.link_name) for m in msgs for lk in m.links
            if lk.event == LinkContact.EVENT_ONSET]


def status(diag: DiagnosticArray, topic: str) -> DiagnosticStatus | None:
    return next((s for s in diag.status if s.name.endswith(topic)), None)


def double(name: str, value: float) -> ParameterMsg:
    return ParameterMsg(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                        double_value=value))


def get_doubles(probe, *names: str) -> list[float]:
    res = probe.call(GetParameters, f"{NODE}/get_parameters", GetParameters.Request(names=names))
    assert res is not None
    return [v.double_value for v in res.values]


def started(start_graph, **params):
    running = start_graph(detector_graph(**params))
    running.wait_ready(timeout=30)
    return running


# ---------------------------------------------------------------------------- unit: messages
@pytest.mark.unit
def test_contact_state_conversion():
    links = {"f0_proximal": LinkContactState("f0_proximal", True,
                                             frozenset({"piezo", "deflection"}), "onset",
                                             0.02, 0.5, 12.0, 0.1),
             "f0_distal": LinkContactState("f0_distal", False, frozenset(), "removal"),
             "f1_distal": LinkContactState("f1_distal"),
             "palm": LinkContactState("palm", True, frozenset({"tactile"}), None, 0.03, 0.2)}
    state = HandContactState(7, 1.25, links, "ambiguous", "x")
    msg = contact_state_msg(state, IHY)
    a, b, c, palm = msg.links
    assert msg.tick == 7 and msg.header.stamp.sec == 1 and msg.header.stamp.nanosec == 250_000_000
    assert a.sources == LinkContact.SOURCE_PIEZO | LinkContact.SOURCE_DEFLECTION
    assert sources_from_mask(a.sources) == {"piezo", "deflection"}
    assert (a.event, b.event, c.event) == (LinkContact.EVENT_ONSET, LinkContact.EVENT_REMOVAL,
                                           LinkContact.EVENT_NONE)
    assert a.location_valid and a.location_along_link == 0.02 and a.force_n == 0.5
    # in the URDF link frame: along +y of a finger link, on its taxel strip (half the finger
    # thickness towards the closing side, -x); across the i-HY palm along +x, on its surface
    half = IHY.params["finger_thickness_m"] / 2
    assert (a.location.x, a.location.y, a.location.z) == (-half, 0.02, 0.0)
    assert (palm.location.x, palm.location.y, palm.location.z) == (0.03, 0.0, 0.0)
    assert not b.location_valid and math.isnan(b.location_along_link) and math.isnan(b.force_n)
    assert math.isnan(c.piezo_snr) and math.isnan(c.deflection_rad) and c.sources == 0
    assert msg.error_state == ContactState.ERROR_AMBIGUOUS
    # a silent input found by the node turns the state stale, naming it
    stale = contact_state_msg(state, IHY, extra_stale=("/hand/piezo",))
    assert stale.error_state == ContactState.ERROR_SENSOR_STALE
    assert list(stale.stale_inputs) == ["/hand/piezo"] and "/hand/piezo" in stale.error_detail


@pytest.mark.unit
def test_flexure_angles_use_the_calibration():
    from grasp_nodes.core.flexure_calibration_tool import load_calibration_yaml
    from grasp_nodes.nodes.contact_detector_tick import FlexureAngles

    hand = HandInfo("toy", ("f0",), (LinkInfo("f0_distal", "f0", 1, 0.05),), (), "none",
                    flexure_joints=("f0_flex",), flexure_sensor_type="phototransistor")
    angles = FlexureAngles(hand)
    cal = load_calibration_yaml(CONFIG.parent / "flexure_calibration.yaml", "phototransistor")
    v = np.array([[2.0, 2.1, 1.9, 2.2], [2.5, 2.0, 1.5, 2.4]])
    names, theta, t = angles.angles(SampleBatch(("f0_flex/0", "f0_flex/1", "f0_flex/2",
                                                 "f0_flex/3"), 1.0, 0.005, v))
    assert names == ("f0_flex",) and t == pytest.approx(1.005)
    assert theta[0] == pytest.approx(cal.predict(v[-1])[0])  # flexion of the LAST sample


@pytest.mark.unit
def test_fibre_flexure_angles_integrated_together_equal_each_joints_calibration():
    """The i-HY's fibre joints go through eq. 3.1 in one stacked integration (session 6, for
    the detector's CPU per tick): the angles are each joint's own calibration.predict, and a
    joint whose channels the batch lacks is left out, as before."""
    from grasp_nodes.nodes.contact_detector_tick import FlexureAngles, resolve_hand

    angles = FlexureAngles(resolve_hand("ihy"))
    assert angles._stacked and len(angles.joints) == 3
    names = [f"{j}/{k}" for j in angles.joints for k in range(angles.n_channels)]
    rng = np.random.default_rng(1)
    for _ in range(20):
        alpha = rng.uniform(-0.4, 0.4, (4, len(names) // 2))
        v = np.empty((4, len(names)))
        v[:, 0::2], v[:, 1::2] = 2.0 * (1 + alpha), 2.0 * (1 - alpha)
        got_names, theta, _ = angles.angles(SampleBatch(tuple(names), 0.0, 0.001, v))
        assert got_names == angles.joints
        want = [angles.calibrations[j].predict(v[-1, 8 * i:8 * i + 8])[0]
                for i, j in enumerate(angles.joints)]
        np.testing.assert_allclose(theta, want, rtol=0, atol=1e-12)
    partial = SampleBatch(tuple(names[:16]), 0.0, 0.001, v[:, :16])  # third joint missing
    got_names, theta, _ = angles.angles(partial)
    assert got_names == angles.joints[:2] and len(theta) == 2


# ---------------------------------------------------------------------------- integration
@pytest.mark.integration
def test_piezo_onset_on_the_right_link_and_tick(start_graph, ros_probe):
    started(start_graph)
    feed = Feed(ros_probe)
    feed.run_noise(range(60), onset_at={40: "f1_distal"})
    feed.wait_tick(59)
    msgs = feed.by_tick()
    assert sorted(msgs) == list(range(60))  # one state per tick, tick numbers carried over
    assert onsets(msgs.values()) == [(40, "f1_distal")]
    hit = link(msgs[40], "f1_distal")
    assert hit.in_contact and hit.sources & LinkContact.SOURCE_PIEZO and hit.piezo_snr > 7.0
    assert not link(msgs[39], "f1_distal").in_contact
    assert link(msgs[59], "f1_distal").in_contact  # piezo latch holds until a removal
    assert msgs[40].header.stamp.sec == 0 and abs(msgs[40].header.stamp.nanosec - 410e6) < 1e3
    assert all(m.error_state == ContactState.ERROR_NONE for m in msgs.values())


@pytest.mark.integration
def test_bad_parameters_rejected_old_value_kept_and_set_threshold(start_graph, ros_probe):
    started(start_graph)
    srv = f"{NODE}/set_parameters"
    res = ros_probe.call(SetParameters, srv, SetParameters.Request(parameters=[
        double("piezo.baseline_cutoff_hz", -1.0)]))
    assert res is not None and not res.results[0].successful
    assert "baseline_cutoff_hz" in res.results[0].reason
    res = ros_probe.call(SetParameters, srv, SetParameters.Request(parameters=[
        double("piezo.snr_threshold", math.nan)]))
    assert not res.results[0].successful and "nan" in res.results[0].reason
    assert get_doubles(ros_probe, "piezo.baseline_cutoff_hz", "piezo.snr_threshold") == [0.1, 7.0]

    bad = ros_probe.call(SetThreshold, f"{NODE}/set_threshold",
                         SetThreshold.Request(name="piezo.snr_threshold", value=-3.0))
    assert not bad.success and "snr_threshold" in bad.message
    bad = ros_probe.call(SetThreshold, f"{NODE}/set_threshold",
                         SetThreshold.Request(name="piezo.no_such", value=1.0))
    assert not bad.success and "not a numeric" in bad.message
    assert get_doubles(ros_probe, "piezo.snr_threshold") == [7.0]
    ok = ros_probe.call(SetThreshold, f"{NODE}/set_threshold",
                        SetThreshold.Request(name="piezo.snr_threshold", value=1e6))
    assert ok.success, ok.message
    assert get_doubles(ros_probe, "piezo.snr_threshold") == [1e6]  # the ROS parameter follows
    # and the detector uses it: the transient that gives an onset at 7 gives none at 1e6
    feed = Feed(ros_probe)
    feed.run_noise(range(30), onset_at={20: "f0_proximal"})
    feed.wait_tick(29)
    assert onsets(feed.contacts) == []


@pytest.mark.integration
def test_hand_switch_and_zero_tactile(start_graph, ros_probe):
    started(start_graph)
    res = ros_probe.call(Trigger, f"{NODE}/zero_tactile", Trigger.Request())
    assert res is not None and not res.success and "no taxels" in res.message  # sdm
    srv = f"{NODE}/set_parameters"
    hand = ParameterMsg(name="hand", value=ParameterValue(
        type=ParameterType.PARAMETER_STRING, string_value="no_such_hand"))
    res = ros_probe.call(SetParameters, srv, SetParameters.Request(parameters=[hand]))
    assert not res.results[0].successful and "unknown hand" in res.results[0].reason
    hand.value.string_value = "ihy"
    res = ros_probe.call(SetParameters, srv, SetParameters.Request(parameters=[hand]))
    assert res.results[0].successful, res.results[0].reason

    feed = Feed(ros_probe)
    rest = np.full(len(TAXELS), 101_325.0)  # raw absolute pressure, offset included (§5.3)
    loaded = rest.copy()
    # 1 kPa on one f0_distal taxel = 0.067 N > the §5.4.1 40 mN threshold
    loaded[TAXELS.index("f0_distal_1")] += 1000.0
    for k in range(10):
        feed.tick(k, taxels=rest, ihy_joints=True)
    for k in range(10, 20):
        feed.tick(k, taxels=loaded, ihy_joints=True)
    feed.wait_tick(19)
    msgs = feed.by_tick()
    before = link(msgs[19], "f0_distal")
    assert not link(msgs[9], "f0_distal").in_contact
    assert before.in_contact and before.sources & LinkContact.SOURCE_TACTILE
    assert before.force_n == pytest.approx(1000.0 * NEWTON_PER_PA, rel=1e-3)
    assert before.location_valid and before.location_along_link == pytest.approx(0.0225)
    assert msgs[19].error_state == ContactState.ERROR_NONE

    res = ros_probe.call(Trigger, f"{NODE}/zero_tactile", Trigger.Request())
    assert res.success, res.message
    for k in range(20, 30):
        feed.tick(k, taxels=loaded, ihy_joints=True)
    feed.wait_tick(29)
    after = feed.by_tick()
    assert not link(after[29], "f0_distal").in_contact  # the load became the new zero


@pytest.mark.integration
def test_silent_sensor_and_silent_tick_are_reported(start_graph, ros_probe):
    started(start_graph, **{"stale.wall_timeout_s": 0.3, "diagnostics_period_s": 0.1})
    feed = Feed(ros_probe)
    feed.run_noise(range(20))
    feed.wait_tick(19)
    t_end = time.monotonic() + 1.0
    k = 20
    while time.monotonic() < t_end:  # ticks go on, the piezo stream is silent
        feed.tick(k)
        k += 1
        ros_probe.spin_until(lambda: False, 0.008)
    last = feed.wait_tick(k - 1)
    msgs = feed.by_tick()
    assert msgs[19].error_state == ContactState.ERROR_NONE
    assert last.error_state == ContactState.ERROR_SENSOR_STALE
    assert list(last.stale_inputs) == ["/hand/piezo"]
    # stale after stale.piezo_timeout_s = 0.05 s of sensor time (design.md rates): tick ~25
    first_stale = min(t for t, m in msgs.items() if m.error_state)
    assert 24 <= first_stale <= 26
    diag = feed.diagnostics[-1]
    assert status(diag, "/hand/piezo").level in (DiagnosticStatus.WARN, DiagnosticStatus.ERROR)
    assert status(diag, "/sim/tick").level == DiagnosticStatus.OK

    # now /sim/tick stops: no /contacts, only /diagnostics
    n_contacts, n_diag = len(feed.contacts), len(feed.diagnostics)
    ros_probe.spin_until(lambda: False, 0.8)
    assert len(feed.contacts) == n_contacts
    assert len(feed.diagnostics) > n_diag
    assert status(feed.diagnostics[-1], "/sim/tick").level in (DiagnosticStatus.WARN,
                                                               DiagnosticStatus.ERROR)


@pytest.mark.integration
def test_bad_messages_are_counted_and_skipped(start_graph, ros_probe):
    running = started(start_graph, **{"diagnostics_period_s": 0.1})
    feed = Feed(ros_probe)
    feed.run_noise(range(10))
    wrong_size = piezo_msg(SampleBatch(PADS, 0.101, 1e-3, feed.noise()))
    wrong_size.voltage = wrong_size.voltage[:-3]
    unknown_pad = piezo_msg(SampleBatch((*PADS[:-1], "f9_distal"), 0.111, 1e-3, feed.noise()))
    nan_data = feed.noise()
    nan_data[4, 2] = math.nan
    with_nan = piezo_msg(SampleBatch(PADS, 0.121, 1e-3, nan_data))
    for k, bad in zip((10, 11, 12), (wrong_size, unknown_pad, with_nan), strict=True):
        feed.piezo.publish(bad)
        feed.tick(k, announce={"/hand/piezo": 1})
    bad_tick = SimTick(tick=13, sim_time_s=0.14, period_s=PERIOD, topics=["/hand/piezo"],
                       message_counts=[])
    feed.tick_pub.publish(bad_tick)
    feed.run_noise(range(14, 40), onset_at={30: "f2_proximal"})
    feed.wait_tick(39)
    assert running.returncode is None  # still alive
    msgs = feed.by_tick()
    assert onsets(msgs.values()) == [(30, "f2_proximal")]
    assert {10, 11, 12} <= set(msgs)  # incomplete ticks processed, not stalling the rest
    assert 13 not in msgs
    ros_probe.spin_until(lambda: False, 0.3)
    summary = status(feed.diagnostics[-1], "processing")
    values = {kv.key: kv.value for kv in summary.values}
    assert values["rejected.piezo"] == "3" and values["rejected.tick"] == "1"
    assert summary.level == DiagnosticStatus.WARN


@pytest.mark.integration
def test_timer_tick_source_without_sim_tick(start_graph, ros_probe):
    started(start_graph, tick_source="timer")
    feed = Feed(ros_probe, sim_tick=False)
    t0 = ros_probe.node.get_clock().now().nanoseconds * 1e-9
    for k in range(40):  # a driver stamping with its (= the ROS) clock, no /sim/tick
        data = feed.noise()
        if k == 30:
            data[3:, PADS.index("f3_distal")] -= 0.2 * PIEZO_V_PER_N * np.exp(-np.arange(7) / 3)
        feed.piezo.publish(piezo_msg(SampleBatch(PADS, t0 + k * PERIOD, 1e-3, data)))
        names = tuple(f"{j}/{c}" for j in SDM.flexure_joints for c in range(4))
        feed.flexure.publish(flexure_msg(SampleBatch(  # the SDM joints' sensors (§3.2)
            names, t0 + (k + 1) * PERIOD, PERIOD, np.ones((1, len(names)))), "phototransistor"))
        ros_probe.spin_until(lambda: False, PERIOD)
    ros_probe.spin_until(lambda: onsets(feed.contacts), 3.0)
    assert [name for _, name in onsets(feed.contacts)] == ["f3_distal"]
    assert any(m.error_state == ContactState.ERROR_NONE for m in feed.contacts)
    # the stream stops: timer ticks go on and report it stale (wall time and sensor time)
    ros_probe.spin_until(lambda: False, 0.8)
    assert feed.contacts[-1].error_state == ContactState.ERROR_SENSOR_STALE
    assert set(feed.contacts[-1].stale_inputs) == {"/hand/piezo", "/hand/flexure"}


@pytest.mark.integration
def test_namespaced_detector_takes_the_param_file(start_graph, ros_probe, tmp_path):
    """config/contact_detector.yaml's section reaches the node in any namespace: a copy with
    other values (a detector threshold, a node-level read-only value) given to a detector in
    namespace 'left' is what /left/contact_detector runs. A bare `contact_detector:` key
    (the file's detector section before session 8) would leave the defaults here."""
    doc = yaml.safe_load(CONFIG.read_text())
    params = doc["/**/contact_detector"]["ros__parameters"]
    params["tactile"]["threshold_n"] = 0.05
    params["piezo"]["snr_threshold"] = 9.0
    params["qos_depth"] = 50
    edited = tmp_path / "contact_detector.yaml"
    edited.write_text(yaml.safe_dump(doc))
    running = start_graph(GraphSpec(nodes=(NodeSpec(
        "contact_detector", "grasp_nodes.nodes.contact_detector_node:main", namespace="left",
        param_files=(edited,), parameters={"hand": "sdm"}, wait_topics=("contacts",)),)))
    running.wait_ready(timeout=30)
    res = ros_probe.call(GetParameters, "/left/contact_detector/get_parameters",
                         GetParameters.Request(names=["tactile.threshold_n",
                                                      "piezo.snr_threshold", "qos_depth"]))
    assert res is not None, "no /left/contact_detector/get_parameters"
    got = [res.values[0].double_value, res.values[1].double_value, res.values[2].integer_value]
    assert got == [0.05, 9.0, 50]
