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
