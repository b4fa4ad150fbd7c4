"""The epoch/tick rule of TickAssembler (docs/design.md "Epochs and ticks"), without ROS graphs.

The wedge of issue #16: after /sim/load_scene the simulator announced tick 0 of the new scene;
every assembler had delivered higher tick numbers already, took tick 0 for a re-announced old
tick and never delivered it, so nobody answered it and the lockstep graph stood still.
"""

from __future__ import annotations

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from grasp_interfaces.msg import SimTick

from grasp_nodes import ros_conversions as rc
from grasp_nodes.core.hand_port import JointSample, SampleBatch

PERIOD = 0.01
PADS = ("f0_proximal", "f0_distal")


def _tick(k: int, epoch: int = 0, start: int = 0, hand: str = "sdm") -> SimTick:
    """SimTick k of an epoch starting at ROS time `start` s, announcing one piezo batch and
    one encoder sample."""
    t = k * PERIOD
    msg = SimTick(tick=k, sim_time_s=t, period_s=PERIOD, lockstep=True, epoch=epoch,
                  epoch_start=Time(sec=start), hand=hand,
                  topics=["/hand/piezo", "/hand/joint_states"], message_counts=[1, 1])
    msg.header.stamp = rc.to_time(t, start)
    return msg


def _sensors(k: int, start: int = 0, value: float = 0.0) -> list[tuple[str, object]]:
    """The tick's sensor messages as the simulator publishes them (ROS-time stamps)."""
    t = k * PERIOD
    data = np.full((10, 2), value)
    piezo = rc.piezo_msg(SampleBatch(PADS, t - PERIOD + 1e-3, 1e-3, data))
    enc = rc.joint_state_msg(JointSample(("f0_prox",), t, np.array([value])))
    return [("piezo", rc.shift_stamp(piezo, start)), ("encoders", rc.shift_stamp(enc, start))]


def _feed(asm: rc.TickAssembler, k: int, epoch: int = 0, start: int = 0,
          value: float = 0.0) -> list:
    for kind, msg in _sensors(k, start, value):
        asm.add(kind, msg)
    asm.add("tick", _tick(k, epoch, start))
    return asm.pop_complete()


@pytest.mark.unit
def test_tick_zero_of_a_new_epoch_is_delivered_not_taken_for_a_repeat():
    asm = rc.TickAssembler({"piezo", "encoders"})
    for k in range(6):
        (batch,) = _feed(asm, k)
        assert (batch.epoch, batch.tick) == (0, k)
    # a load_scene: epoch 1 starts 2 s of ROS time later, its ticks count from 0 again
    (batch,) = _feed(asm, 0, epoch=1, start=2, value=0.5)
    assert (batch.epoch, batch.tick, batch.t) == (1, 0, 0.0)
    assert asm.pop_repeats() == []  # not a repeat of the old tick 0
    assert batch.piezo.data[0, 0] == 0.5  # the new scene's data
    # times inside the epoch: the same floats as the same tick of a freshly started graph
    fresh = rc.TickAssembler({"piezo", "encoders"})
    (same,) = _feed(fresh, 0, value=0.5)
    assert batch.piezo.t_first == same.piezo.t_first
    assert [s.t for s in batch.encoders] == [s.t for s in same.encoders]
    # ticks repeated inside the new epoch are repeats again
    asm.add("tick", _tick(0, epoch=1, start=2))
    assert asm.pop_repeats() == [0]


@pytest.mark.unit
def test_old_epoch_messages_never_join_a_new_epoch_tick():
    asm = rc.TickAssembler({"piezo", "encoders"})
    _feed(asm, 0)
    asm.add("tick", _tick(1))  # tick 1 of epoch 0 announced, its sensors still in flight
    asm.add("tick", _tick(0, epoch=1, start=2))  # the scene changes meanwhile
    assert asm.abandoned == 1  # the old tick 1 is given up: the simulator no longer waits
    for kind, msg in _sensors(1, value=9.0):  # the late messages of the old tick 1
        asm.add(kind, msg)
    assert asm.stale == 2
    assert asm.pop_complete() == []
    for kind, msg in _sensors(0, start=2, value=0.5):
        asm.add(kind, msg)
    (batch,) = asm.pop_complete()
    assert (batch.epoch, batch.tick) == (1, 0) and batch.piezo.data[0, 0] == 0.5
    asm.add("tick", _tick(3, epoch=0))  # a SimTick of the old epoch is stale as well
    assert asm.stale == 3 and asm.pop_complete() == []


@pytest.mark.unit
def test_new_epoch_messages_before_their_tick_are_kept():
    asm = rc.TickAssembler({"piezo", "encoders"})
    _feed(asm, 0)
    _feed(asm, 1)
    for kind, msg in _sensors(0, start=3, value=0.25):  # DDS orders only per topic
        asm.add(kind, msg)
    assert asm.pop_complete() == []
    asm.add("tick", _tick(0, epoch=1, start=3, hand="ihy"))
    (batch,) = asm.pop_complete()
    assert (batch.epoch, batch.tick) == (1, 0)
    assert (asm.epoch, asm.epoch_start_sec, asm.hand) == (1, 3, "ihy")


@pytest.mark.unit
def test_accept_leaves_a_refused_message_out_of_its_tick():
    asm = rc.TickAssembler({"piezo", "encoders"}, accept=lambda kind, _msg: kind != "piezo")
    (batch,) = _feed(asm, 0)
    assert batch.piezo is None and len(batch.encoders) == 1


@pytest.mark.unit
def test_epoch_time_round_trip_is_exact():
    for t in (0.0, 0.01, 0.123456789, 7.77):
        stamp = rc.to_time(t, 1234)
        assert stamp.sec >= 1234
        assert rc.from_time(stamp, 1234) == rc.from_time(rc.to_time(t))
