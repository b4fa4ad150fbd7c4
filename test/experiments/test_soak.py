"""`grasp soak` bookkeeping without a graph: lost-message counting and the summary."""

from __future__ import annotations

import pytest
from builtin_interfaces.msg import Time
from grasp_interfaces.msg import SimTick

from grasp_nodes.experiments import soak
from grasp_nodes.ros_conversions import to_time

PERIOD = 0.01


def _tick(k: int, epoch: int = 0, start: int = 0, counts=(("/hand/taxels", 1),
                                                         ("/hand/joint_states", 2))) -> SimTick:
    msg = SimTick(tick=k, sim_time_s=k * PERIOD, period_s=PERIOD, epoch=epoch,
                  epoch_start=Time(sec=start), topics=[t for t, _ in counts],
                  message_counts=[n for _, n in counts])
    msg.header.stamp = to_time(k * PERIOD, start)
    return msg


def _ns(t: float, start: int = 0) -> int:
    stamp = to_time(t, start)
    return stamp.sec * 1_000_000_000 + stamp.nanosec


@pytest.mark.unit
def test_lost_messages_count_missing_stamps_per_tick_window():
    ticks = [_tick(k) for k in range(1, 4)] + [_tick(1, epoch=1, start=5)]
    stamps = {
        # taxels stamped at their tick (one per tick); tick 2's is missing
        "/hand/taxels": sorted({_ns(0.01), _ns(0.03), _ns(0.01, 5)}),
        # encoders at 200 Hz: two per tick; one of tick 3 missing; a re-send duplicates a stamp
        "/hand/joint_states": sorted({_ns(0.005), _ns(0.01), _ns(0.015), _ns(0.02), _ns(0.025),
                                      _ns(0.005, 5), _ns(0.01, 5)}),
    }
    out = soak._compare(ticks, stamps)
    assert out["ticks"] == 4
    assert out["announced"] == {"/hand/taxels": 4, "/hand/joint_states": 8}
    assert out["lost"] == {"/hand/taxels": 1, "/hand/joint_states": 1}
    assert out["lost_total"] == 2
    # an epoch's stamps never count for another epoch's tick of the same number
    only_new = soak._compare([_tick(1, epoch=1, start=5)], {"/hand/taxels": [_ns(0.01)]})
    assert only_new["lost"]["/hand/taxels"] == 1
    # a topic the recorder subscribed later than /sim/tick: its earlier ticks are not losses
    late = soak._compare([_tick(k) for k in range(1, 4)],
                         {"/hand/taxels": [_ns(0.02), _ns(0.03)],
                          "/hand/joint_states": [_ns(0.015), _ns(0.02), _ns(0.025), _ns(0.03)]})
    assert late["lost"] == {"/hand/taxels": 0, "/hand/joint_states": 0}
    assert late["announced"] == {"/hand/taxels": 2, "/hand/joint_states": 4}


@pytest.mark.unit
def test_summary_rates_and_rss_growth():
    rounds = [soak.Round(0, "load", "surface_grasp", "w", outcome="success", success=True,
                         wall_s=10.0),
              soak.Round(1, "reset", "surface_grasp", "w", outcome="slipped", wall_s=12.0),
              soak.Round(2, "load", "surface_grasp", "w", answered=False, wall_s=30.0)]
    rss = {"start": {"sim_bridge": 100, "skill_executor": 200},
           "end": {"sim_bridge": 105, "skill_executor": 200}}
    s = soak.summarise(rounds, rss, 1.0, realtime=False)
    assert s["rounds"] == 3
    assert s["answered_rate"] == pytest.approx(2 / 3)
    assert s["success_rate"] == pytest.approx(1 / 3)
    assert s["outcomes"] == {"no answer": 1, "slipped": 1, "success": 1}
    assert s["wall_per_round_s"] == {"median": 12.0, "max": 30.0}
    assert s["rss_growth"] == {"sim_bridge": pytest.approx(0.05), "skill_executor": 0.0}
    assert s["rss_growth_max"] == pytest.approx(0.05)
    assert "lockstep" in soak.format_summary({**s, "messages": {}})
    assert s["rss_growth_second_half"] == {}  # no per-round RSS


@pytest.mark.unit
def test_second_half_growth_tells_warm_up_from_a_leak():
    def rounds(mb):
        return [soak.Round(i, "load", "s", "w", rss_mb={"sim": m}) for i, m in enumerate(mb)]

    rss = {"start": {"sim": 100}, "end": {"sim": 108}}
    warm = soak.summarise(rounds([100, 106, 108, 108, 108]), rss, 1.0, realtime=True)
    leak = soak.summarise(rounds([100, 102, 104, 106, 108]), rss, 1.0, realtime=True)
    assert warm["rss_growth"] == leak["rss_growth"] == {"sim": pytest.approx(0.08)}
    assert warm["rss_growth_second_half"] == {"sim": 0.0}
    assert leak["rss_growth_second_half"] == {"sim": pytest.approx(4 / 104)}
    assert "second half: sim +3.8 %" in soak.format_summary({**leak, "messages": {}})


class _FakeRunning:
    domain_id = 0

    class log:  # noqa: N801 - the attribute the soak reads
        say = staticmethod(lambda *_: None)

    def __enter__(self):
        return self

    def __exit__(self, *_):
        return False

    def wait_ready(self, _timeout):
        pass

    def pids(self):
        return {}


class _FakeRecorder:
    stopped = False

    def __init__(self, *_args):
        pass

    def wait_recording(self):
        pass

    def stop(self):
        _FakeRecorder.stopped = True


@pytest.mark.unit
@pytest.mark.parametrize("signal_exc", [SystemExit(143), KeyboardInterrupt()])
def test_a_stopped_soak_writes_its_report_and_stops(tmp_path, monkeypatch, signal_exc):
    """SIGTERM (the launcher's SystemExit) or SIGINT mid-soak: the rounds run so far are
    reported in soak.json, marked stopped, and the stop goes on to the caller."""
    import json

    def rounds_then_stop(running, minutes, rounds, rss, say, checkpoint):
        rounds.append(soak.Round(0, "load", "surface_grasp", "w", outcome="success",
                                 success=True, wall_s=10.0))
        checkpoint()
        partial = json.loads((tmp_path / "out" / "soak.json").read_text())
        assert partial["complete"] is False and len(partial["rounds"]) == 1
        raise signal_exc

    monkeypatch.setattr(soak, "launch", lambda _graph: _FakeRunning())
    monkeypatch.setattr(soak, "GraphRecorder", _FakeRecorder)
    monkeypatch.setattr(soak, "_soak_rounds", rounds_then_stop)
    monkeypatch.setattr(soak, "lost_messages", lambda _bag, _shakes: {"lost_total": 0})
    monkeypatch.setattr(soak, "node_diagnostics", lambda _bag: {})
    monkeypatch.setattr(soak, "recorder_report", lambda _bag: {})
    _FakeRecorder.stopped = False
    with pytest.raises(type(signal_exc)):
        soak.run_soak(1.0, tmp_path / "out", say=lambda *_: None)
    report = json.loads((tmp_path / "out" / "soak.json").read_text())
    assert _FakeRecorder.stopped
    assert report["complete"] is True
    assert report["summary"]["stopped"] in ("SIGINT", "SIGTERM/SIGHUP")
    assert report["summary"]["rounds"] == 1 and report["summary"]["success_rate"] == 1.0
    assert report["summary"]["messages"] == {"lost_total": 0}
    assert [r["outcome"] for r in report["rounds"]] == ["success"]


@pytest.mark.unit
def test_ticks_missing_from_the_bag_are_counted_per_epoch():
    # epoch 0: ticks 3 and 4 of 1..5 missing; epoch 1 starts over at 0 (none missing)
    recorded = {(0, 1): 10, (0, 2): 20, (0, 5): 50, (1, 0): 60, (1, 1): 70,
                (1, 300): 400}  # epoch 1: a 3 s shake steps 298 ticks nobody announces
    assert soak._missing_ticks(recorded, shakes=[(75, 390)]) == 2
    assert soak._missing_ticks(recorded) == 2 + 298


@pytest.mark.unit
def test_recorder_report_reads_the_recorders_counts_and_its_intake_lag(tmp_path):
    """DDS-reported losses come from the recorder's grasp_record_stats record; the intake lag
    is receive time minus the wall-clock stamp of each /diagnostics message."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import serialize_message

    from grasp_nodes.bag.recorder import BagWriter
    from grasp_nodes.nodes.recorder_node import STATS_METADATA_NAME

    writer = BagWriter(tmp_path / "bag")
    writer.add_topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray")
    for k, lag_ms in enumerate((1, 3, 250)):
        msg = DiagnosticArray()
        msg.header.stamp.sec = 100 + k
        writer.write("/diagnostics", serialize_message(msg), (100 + k) * 10**9 + lag_ms * 10**6)
    writer.add_metadata(STATS_METADATA_NAME, {
        "/diagnostics/received": "3", "/diagnostics/written": "3", "/diagnostics/lost": "0",
        "/hand/joint_states/received": "90", "/hand/joint_states/written": "90",
        "/hand/joint_states/lost": "10"})
    writer.close()
    rep = soak.recorder_report(tmp_path / "bag")
    assert rep["received_total"] == 93 and rep["written_total"] == 93
    assert rep["dds_lost"] == {"/hand/joint_states": 10} and rep["dds_lost_total"] == 10
    assert rep["lag_s"]["p50"] == pytest.approx(0.003)
    assert rep["lag_s"]["max"] == pytest.approx(0.25) and rep["lag_s"]["n"] == 3
    assert "10 lost in DDS" in soak.format_summary(
        {**soak.summarise([], {"start": {}, "end": {}}, 1.0, False), "recorder": rep})
