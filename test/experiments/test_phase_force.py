"""The planar mount force per skill state (experiments.phase_force): the runner's filter, split."""

from __future__ import annotations

import numpy as np
import pytest

from grasp_nodes.core.force_metrics import PlanarForceMonitor
from grasp_nodes.core.hand_port import SampleBatch
from grasp_nodes.experiments.phase_force import AFTER_SKILL, PhasePlanarForce


def _batch(fx, fy=None) -> SampleBatch:
    fx = np.asarray(fx, dtype=float)
    fy = np.zeros_like(fx) if fy is None else np.asarray(fy, dtype=float)
    return SampleBatch(("fx", "fy", "fz"), 0.0, 1e-3, np.column_stack([fx, fy, 5 + fx]))


@pytest.mark.unit
def test_the_largest_state_value_is_the_runners_trial_maximum():
    rng = np.random.default_rng(3)
    phases, whole = PhasePlanarForce(), PlanarForceMonitor()
    states = ["move_to_target"] * 7 + ["close"] * 9 + ["lift"] * 6 + [AFTER_SKILL] * 3
    for s in states:
        b = _batch(rng.normal(0, 4, 10), rng.normal(0, 4, 10))  # 10 samples a tick
        phases.update(b, s)
        whole.update(b)
    by = phases.by_phase
    assert list(by) == ["move_to_target", "close", "lift", AFTER_SKILL]
    assert max(v for v in by.values() if v is not None) == whole.max_n
    assert phases.max_before() == max(by["move_to_target"], by["close"])


@pytest.mark.unit
def test_a_lift_peak_is_not_the_close_force():
    """PD +20 mm of session 8: 13.0 N in the close, 19.8 N in the lift. The trial maximum is
    the lift's; the close's (before the lift) is what §5.4.4 measures."""
    phases = PhasePlanarForce()
    for _ in range(5):
        phases.update(_batch([1.0] * 10), "move_to_target")
    for _ in range(5):
        phases.update(_batch([13.0] * 10), "close")
    for _ in range(5):
        phases.update(_batch([19.8] * 10), "lift")
    for _ in range(3):  # back in a closing state after the lift: still after the lift
        phases.update(_batch([30.0] * 10), "close")
    assert phases.max_before() == pytest.approx(13.0)
    assert phases.by_phase["lift"] == pytest.approx(19.8)
    assert phases.by_phase["close"] == pytest.approx(30.0)  # both close runs folded


@pytest.mark.unit
def test_no_force_means_none_not_zero():
    phases = PhasePlanarForce()
    phases.update(None, "close")  # no F/T mount: the batch has no wrench
    phases.update(_batch([5.0] * 3), "close")  # fewer samples than the 20-sample window
    assert phases.max_before() is None
    assert phases.by_phase == {"close": None}
