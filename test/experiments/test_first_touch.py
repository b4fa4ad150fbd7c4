"""The first-touch diagnostic (grasp_nodes.experiments.first_touch): its classification and
summary on made-up records, and the watcher on real trials of the tape roll."""

from __future__ import annotations

import math

import pytest

from grasp_nodes.experiments import first_touch as ft

STATE_AT = {"move_to_target": 1.0, "close": 2.5, "settle": 3.5}  # the close starts at 2 s


def _record(x_mm: int, success: bool, touches: dict[str, tuple[str, float]]) -> dict:
    return {"offset": [x_mm / 1000, 0.0, 0.0], "success": success,
            "outcome": "success" if success else "missed",
            "state_trace": [[0.0, "move_to_target"], [2.0, "close"], [3.0, "settle"],
                            [4.0, "lift"]],
            "first_touch": {"first": {f: {"t_s": STATE_AT[s], "state": s,
                                          "link": f"{f}_distal", "normal_z": nz}
                                      for f, (s, nz) in touches.items()},
                            "at_close_start": {}, "from_above_nz": ft.FROM_ABOVE_NZ}}


@pytest.mark.unit
def test_only_a_touch_from_above_before_the_close_counts_as_landing_on_top():
    assert ft.landed_from_above(_record(0, False, {"f0": ("move_to_target", 0.53)}))
    assert not ft.landed_from_above(_record(0, False, {"f0": ("move_to_target", 0.49)}))
    assert not ft.landed_from_above(_record(0, False, {"f0": ("close", 0.9)}))  # closing onto it
    assert not ft.landed_from_above(_record(0, False, {"f0": ("settle", 0.9)}))  # after it
    assert not ft.landed_from_above(_record(0, True, {}))


@pytest.mark.unit
def test_summary_counts_cells_and_the_cells_one_condition_holds_alone():
    a = [_record(0, True, {"f0": ("move_to_target", 0.6)}), _record(20, True, {}),
         _record(40, False, {})]
    b = [_record(0, False, {"f0": ("move_to_target", 0.6)}), _record(20, True, {}),
         _record(40, False, {"f1": ("move_to_target", 0.7)})]
    a[0]["encloses"] = True  # held around the object: a primary grasp
    s = ft.summarize({"A": a, "B": b})
    got = dict(s["conditions"]["A"])
    rate = got.pop("held rate")
    assert got.pop("by_cell")[0] == [0, 0, 0, "success", True, True]
    assert got.pop("primary grasps") == {"from above": 1, "not from above": 0}
    assert got == {"cells": 3, "held, from above": 1, "held, not from above": 1,
                   "failed, from above": 0, "failed, not from above": 1}
    assert (rate["from above"]["held"], rate["from above"]["of"]) == (1, 1)
    lo, hi = rate["not from above"]["interval"]
    assert rate["not from above"]["of"] == 2 and lo < 0.5 < hi
    assert s["conditions"]["B"]["failed, from above"] == 2
    only_a = s["pairs"]["A holds, B does not"]
    assert only_a["cells"] == [[0, 0, 0]] and only_a["B landed from above"] == 1
    assert s["pairs"]["B holds, A does not"]["cells"] == []
    turned = [{**_record(0, True, {}), "offset": [0.0, 0.0, math.radians(a)]} for a in (0, 90)]
    assert ft.summarize({"A": turned})["conditions"]["A"]["cells"] == 2  # yaw cells apart


@pytest.mark.integration
def test_the_watcher_records_each_touching_finger_once_with_the_side_it_came_from():
    # the hand centred over the roll: the fingers close onto its side wall, nothing from above
    rec = ft.trial_with_touches("open_loop_close", "tape_roll", hand="ihy_stiff", seed=0)
    first = rec["first_touch"]["first"]
    assert rec["success"] and set(first) == {"f0", "f1", "f2"}, rec["first_touch"]
    assert all(t["state"] == "close" and abs(t["normal_z"]) < ft.FROM_ABOVE_NZ
               for t in first.values()), first
    assert not ft.landed_from_above(rec)
