"""WarnOnce prints a cause once; WarningTally counts what a run printed, by cause."""

from __future__ import annotations

import logging

import pytest

from grasp_nodes.core.warn_once import WarnOnce, tally_warnings
from grasp_nodes.experiments.generality import warning_summary


@pytest.mark.unit
def test_one_cause_is_warned_once_whatever_its_arguments(caplog):
    log = logging.getLogger("test.warn_once")
    once = WarnOnce(log)
    with caplog.at_level(logging.DEBUG, logger="test.warn_once"):
        for v in range(4):
            once.warning("value %d too high", v)
        once.warning("another cause %s", "x")
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert [r.getMessage() for r in warnings] == ["value 0 too high", "another cause x"]
    assert sum("repeat" in r.getMessage() for r in caplog.records) == 3
    assert once.counts["value %d too high"] == 4


@pytest.mark.unit
def test_tally_counts_repeats_by_template_and_detaches():
    log = logging.getLogger("test.tally")
    with tally_warnings() as tally:
        log.warning("target %s clamped", 1)
        log.warning("target %s clamped", 2)
        log.error("broken %s", "a")
        log.info("not counted")
    log.warning("after the block")
    assert tally.total() == 3
    assert tally.repeated() == [{"logger": "test.tally", "message": "target %s clamped",
                                 "count": 2}]


@pytest.mark.unit
def test_generality_summary_names_repeated_causes_and_skips_uncounted_trials():
    rep = [{"logger": "a", "message": "m %s", "count": 3}]
    trials = [{"warnings": {"total": 3, "repeated": rep}},
              {"warnings": {"total": 1, "repeated": []}},
              {"warnings": {"total": 0, "repeated": []}},
              {"warnings": None}, {}]
    assert warning_summary(trials) == {"counted": 3, "warned": 2, "repeated": 1,
                                       "repeated_causes": {"m %s": 1}}
