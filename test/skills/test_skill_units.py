"""Unit tests of the skill framework against a scripted fake port (no simulation)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grasp_nodes.core.contact_fusion import HandContactState, LinkContactState
from grasp_nodes.core.errors import SkillError
from grasp_nodes.core.force_metrics import PlanarForceMonitor
from grasp_nodes.core.hand_port import HandInfo, LinkInfo, SampleBatch, SensorBatch
from grasp_nodes.core.skills import SKILLS, SkillRequest, make_skill
from grasp_nodes.core.skills.ihy_common import ContactRelativeClose, Travel
from grasp_nodes.core.skills.runner import SAFE_OPEN_S, RunnerCancel, SkillRun, run_skill

pytestmark = pytest.mark.unit

_LINKS = tuple(LinkInfo(f"{f}_{seg}", f, i, 0.05) for f in ("f0", "f1", "f2")
               for i, seg in enumerate(("proximal", "distal")))
IHY = HandInfo("ihy", ("f0", "f1", "f2"), (*_LINKS, LinkInfo("palm", "", -1, 0.1)),
    tuple(f"{f}_tendon" for f in ("f0", "f1", "f2")), "position")


class FakePort:
    """Scripted port: the arm moves to its target at 5 cm/s; sensors from a script."""

    control_period = 0.01

    def __init__(self, hand: HandInfo) -> None:
        self.hand, self.k, self.pose, self.sent = hand, 0, np.array([0.0, -0.1, 0.1, 0.0]), []

    def now(self) -> float:
        return self.k * self.control_period

    def read(self) -> SensorBatch:
        return SensorBatch(self.k, self.now(), arm_pose=self.pose.copy(),
                           arm_velocity=np.zeros(4))

    def send(self, cmd) -> None:
        self.sent.append(cmd)
        if cmd.arm.mode == "position":
            d = cmd.arm.target[:3] - self.pose[:3]
            step = min(np.linalg.norm(d), 0.0005)
            if step > 0:
                self.pose[:3] += d / np.linalg.norm(d) * step

    def advance(self) -> None:
        self.k += 1


class ScriptedDetector:
    """Contact state from a function of time; optional stale sensor after t_stale."""

    def __init__(self, hand, touching=lambda t: set(), t_stale=math.inf) -> None:
        self.hand, self.touching, self.t_stale = hand, touching, t_stale

    def update(self, batch) -> HandContactState:
        on = self.touching(batch.t)
        links = {lk.name: LinkContactState(lk.name, lk.name in on,
                                           frozenset({"tactile"} if lk.name in on else ()))
                 for lk in self.hand.links}
        st = HandContactState(batch.tick, batch.t, links)
        if batch.t > self.t_stale:
            st.error_state, st.error_detail = "sensor_stale", "no data for /hand/taxels"
        return st


def test_registry_names_hands_and_templates():
    assert set(SKILLS) >= {"reactive_align_grasp", "feed_forward_grasp", "contact_relative_close",
                           "open_loop_close", "tactile_force_close", "surface_grasp",
                           "pinch_grasp", "fingerwalk"}
    for cls in SKILLS.values():
        assert cls.hands and cls.template_object


@pytest.mark.parametrize("override, words", [
    ({"bogus": 1.0}, "no parameter"), ({"tighten_m": float("nan")}, "finite"),
    ({"tighten_m": 1.0}, "outside"), ({"tighten_m": "x"}, "number")])
def test_bad_overrides_rejected(override, words):
    with pytest.raises(SkillError, match=words):
        make_skill("contact_relative_close", override)


@pytest.mark.parametrize("target, words", [
    ((float("nan"), 0, 0.1, 0), "finite"), ((5.0, 0, 0.1, 0), "workspace"), ((1, 2), "4 numbers")])
def test_bad_requests_rejected_before_anything_is_sent(target, words):
    port = FakePort(IHY)
    with pytest.raises(SkillError, match=words):
        run_skill(make_skill("contact_relative_close"), port, ScriptedDetector(IHY),
                  SkillRequest(target=target))
    assert port.sent == []


def test_unknown_skill_and_wrong_hand():
    with pytest.raises(SkillError, match="unknown skill"):
        make_skill("grab_everything")
    sk = make_skill("reactive_align_grasp")
    with pytest.raises(SkillError, match="runs on"):
        sk.start(SkillRequest(target=(0, 0, 0.1, 0)), IHY, 0.0)


def test_empty_request_needs_perception():
    with pytest.raises(SkillError, match="perception"):
        run_skill(make_skill("contact_relative_close"), FakePort(IHY), ScriptedDetector(IHY))


def test_contact_relative_close_stops_each_finger_and_tightens_4mm():
    tr = Travel(IHY, 0.045)
    crc = ContactRelativeClose(tr, IHY.fingers, rate=0.01, beyond_m=0.01, tighten_m=0.004,
                               dt=0.01)
    det = ScriptedDetector(IHY, lambda t: {"f0_distal"} if t >= 0.5 else set())
    t, done = 0.0, False
    while not done and t < 20:
        done = crc.step(IHY, det.update(SensorBatch(0, t)))
        t += 0.01
    assert crc.stopped == {"f0": "contact", "f1": "limit", "f2": "limit"}
    # f0 touched after 0.5 s (5 mm), the others stopped 10 mm beyond it; all +4 mm
    assert tr.s["f0"] == pytest.approx(0.005 + 0.004, abs=2e-4)
    assert tr.s["f1"] == pytest.approx(0.015 + 0.004, abs=2e-4)


def test_contact_relative_close_keeps_closing_a_fingertip_resting_on_the_object():
    """§5.4.3 "stopping when it contacts an object": a palmar contact present at the start
    stops that finger at once; a fingertip end resting on the object (only the distal-most
    taxel reads it) does not, until the contact moves onto the palmar taxels."""
    taxels = (0.01, 0.02, 0.03)  # 3 distal taxels (§6.3), centres from the link base
    hand = HandInfo("ihy", IHY.fingers, tuple(
        LinkInfo(lk.name, lk.finger, lk.index, lk.length_m,
                 taxels=tuple(f"{lk.name}_{k}" for k in range(3)), taxel_positions_m=taxels)
        for lk in IHY.links), IHY.actuators, IHY.actuator_mode)
    tip, palmar = taxels[-1], taxels[0]

    def state(t: float) -> HandContactState:
        where = {"f1_distal": palmar, "f2_distal": tip if t < 0.3 else palmar}
        links = {lk.name: LinkContactState(lk.name, lk.name in where,
                                           frozenset({"tactile"} if lk.name in where else ()),
                                           location_along_link=where.get(lk.name, math.nan))
                 for lk in hand.links}
        return HandContactState(0, t, links)

    tr = Travel(hand, 0.045)
    crc = ContactRelativeClose(tr, hand.fingers, rate=0.01, beyond_m=0.01, tighten_m=0.004,
                               dt=0.01)
    t, done = 0.0, False
    while not done and t < 20:
        done = crc.step(hand, state(t))
        t += 0.01
    assert crc.stopped == {"f1": "contact", "f2": "contact", "f0": "limit"}
    assert tr.s["f1"] == pytest.approx(0.004, abs=2e-4)  # stopped at once, then +4 mm
    assert tr.s["f2"] == pytest.approx(0.003 + 0.004, abs=3e-4)  # closed until t = 0.3 s


def test_stale_sensor_mid_skill_aborts_and_opens_the_hand():
    port = FakePort(IHY)
    det = ScriptedDetector(IHY, t_stale=0.3)
    res = run_skill(make_skill("contact_relative_close"), port, det,
                    SkillRequest(target=(0.0, -0.05, 0.1, 0.0)))
    assert res.outcome == "aborted" and not res.success
    assert "stale" in res.reason
    last = port.sent[-1]
    assert last.arm.mode == "stop"
    assert all(v == 0.0 for v in last.hand.setpoints.values())


def test_exception_in_skill_aborts_safely():
    sk = make_skill("open_loop_close")
    sk._on_move_to_target = lambda *a: 1 / 0
    port = FakePort(IHY)
    res = run_skill(sk, port, ScriptedDetector(IHY), SkillRequest(target=(0, -0.05, 0.1, 0)))
    assert res.outcome == "aborted" and "ZeroDivisionError" in res.reason
    assert port.sent[-1].arm.mode == "stop"


def _stepped(run: SkillRun, det, port: FakePort, ticks: int, **step_kw) -> list:
    """Step `run` like the executor does, one tick per call, until it is over: (ticked, cmd)
    per tick. `det` None: no contact state for any tick."""
    out = []
    for _ in range(ticks):
        batch = port.read()
        cmd = run.step(batch, det.update(batch) if det is not None else None, **step_kw)
        if cmd is None:
            break
        out.append((run.ticked, cmd))
        port.send(cmd)
        port.advance()
    return out


def test_skill_run_step_cancel_then_the_safe_stop_then_over():
    """The per-tick step the executor node calls: a cancel is seen on the next tick, which the
    safe stop already answers (arm stop, hand open) for SAFE_OPEN_S of ticks; then None."""
    port, det, cancel = FakePort(IHY), ScriptedDetector(IHY), RunnerCancel()
    run = SkillRun(make_skill("contact_relative_close"), cancel)
    run.begin(SkillRequest(target=(0.0, -0.05, 0.1, 0.0)), IHY, port.control_period, port.now())
    steps = _stepped(run, det, port, 10)
    assert len(steps) == 10 and all(ticked for ticked, _ in steps) and not run.skill.done
    cancel.cancel("stop now")
    cancel.cancel("a second reason")  # the first reason stands
    steps = _stepped(run, det, port, 1000)
    assert len(steps) == math.ceil(SAFE_OPEN_S / port.control_period)
    assert not any(ticked for ticked, _ in steps)
    assert all(c.arm.mode == "stop" and set(c.hand.setpoints.values()) == {0.0}
               for _, c in steps)
    assert run.over and run.step(port.read(), None) is None
    res = run.finish_result()
    assert (res.outcome, res.reason) == ("aborted", "stop now")


def test_skill_run_step_missing_contacts_and_time_limit():
    port = FakePort(IHY)
    run = SkillRun(make_skill("contact_relative_close"))
    run.begin(SkillRequest(target=(0.0, -0.05, 0.1, 0.0)), IHY, port.control_period, 0.0)
    assert run.step(port.read(), None) is not None and run.ticked  # None contacts may tick
    steps = _stepped(run, None, port, 1000, missing_contacts="contact_detector silent: test")
    assert steps and not steps[0][0] and run.skill.result.reason == "contact_detector silent: test"
    port = FakePort(IHY)
    run = SkillRun(make_skill("contact_relative_close"), limit_s=0.2)
    run.begin(SkillRequest(target=(0.0, -0.05, 0.1, 0.0)), IHY, port.control_period, 0.0)
    _stepped(run, ScriptedDetector(IHY), port, 1000)
    assert run.skill.result.reason == "runner time limit 0.2 s exceeded"
    assert run.skill.result.duration_s == pytest.approx(0.21)


def test_fingerwalk_stops_on_palm_contact_or_times_out():
    port = FakePort(IHY)
    def touching(t):  # the fingers reach the object 0.3 s into the close, the palm later
        # (a scripted finger stays "touching" while released, so each re-close runs to the
        # travel limit (~4.4 s): the palm arrives after the first walk cycle)
        tips = {"f0_distal", "f1_distal", "f2_distal"} if t > 0.3 else set()
        return tips | ({"palm"} if t > 8 else set())
    res = run_skill(make_skill("fingerwalk"), port, ScriptedDetector(IHY, touching),
                    SkillRequest(target=tuple(port.pose)))
    assert res.outcome == "success" and res.extra["cycles"] >= 1
    port = FakePort(IHY)
    res = run_skill(make_skill("fingerwalk", {"max_cycles": 2}), port,
                    ScriptedDetector(IHY, lambda t: {"f0_distal", "f1_distal", "f2_distal"}),
                    SkillRequest(target=tuple(port.pose)))
    assert res.outcome == "timeout" and res.extra["cycles"] == 2


def test_planar_force_median_rejects_spikes_and_is_streaming():
    mon = PlanarForceMonitor()
    names = ("fx", "fy", "fz", "tx", "ty", "tz")
    data = np.zeros((1000, 6))
    data[:, 0], data[:, 1] = 3.0, 4.0  # |F| = 5 N
    data[::50, 0] = 500.0  # isolated spikes: a 20-sample median removes them (§2.4)
    for k in range(100):
        mon.update(SampleBatch(names, k * 0.01, 0.001, data[k * 10:(k + 1) * 10]))
    assert mon.max_n == pytest.approx(5.0)
    assert len(mon._recent) == len(mon._sorted) == 19  # bounded state
    data[500:520, 0] = 30.0  # a 20 ms plateau survives
    mon.reset()
    mon.update(SampleBatch(names, 0.0, 0.001, data))
    assert mon.max_n == pytest.approx(math.hypot(30, 4))


def test_reactive_press_in_accepts_the_pressed_sides_burst_only():
    """After a distal first contact the skill presses in (its own step, not the thesis'): a
    burst over both segments of the touched side's fingers is that press, not a §2.3 error;
    a burst reaching the other side or the palm still ends the skill as ambiguous."""
    from types import SimpleNamespace

    from grasp_nodes.core.contact_truth_table import Verdict
    from grasp_nodes.core.hand_description import hand_info

    sk = make_skill("reactive_align_grasp")
    sk.hand = hand_info("sdm")
    sk.first_side = -1.0  # f0, f1 (finger_sides: the -x side)

    def abort(state, pads, kind="ambiguous"):
        sk.state = state
        return sk.abort_on_ambiguous(SimpleNamespace(verdict=Verdict(kind, None, pads, "broad",
                                                                     0.0)), 0.0)

    same_side = ("f0_distal", "f1_distal", "f0_proximal", "f1_proximal")
    assert not abort("press_in", same_side)
    assert abort("press_in", (*same_side, "f2_proximal"))
    assert abort("back_up", same_side) and abort("bound_1", same_side)
    assert not abort("close_and_lift", (*same_side, "f2_proximal"))
    sk.first_side = 1.0
    assert abort("press_in", same_side)
    assert not abort("press_in", ("f2_distal", "f3_proximal"))
    assert not abort("press_in", ("f2_distal",), kind="sharp")


def test_contact_relative_as_written_has_no_close_geometry():
    """geometry_rules 0: the §5.4.3 close as written (no met-pair, knuckle or pull rules)."""
    from grasp_nodes.core.hand_description import hand_info

    hand = hand_info("ihy")
    for rules, has in ((1.0, True), (0.0, False)):
        sk = make_skill("contact_relative_close", {"geometry_rules": rules})
        sk.start(SkillRequest(target=(0.0, 0.0, 0.1, 0.0)), hand, 0.0)
        sk.on_arrived(0.0)
        assert (sk.crc.geometry is not None) == has
