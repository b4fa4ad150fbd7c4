"""The link-force diagnostic (grasp_nodes.experiments.link_forces): shares and summary on
made-up records, and on a real trial the links' summed push equals the mount's reading."""

from __future__ import annotations

import numpy as np
import pytest

from grasp_nodes.experiments import link_forces as lf


def _record(links: dict[str, tuple[float, float]], true=None, sensed=None) -> dict:
    total = np.hypot(*np.sum(list(links.values()), axis=0)) if links else 0.0
    return {"offset": [0.0, 0.0, 0.0], "outcome": "success",
            "link_forces": {"peak_n": float(total),
                            "links_n": {k: list(v) for k, v in links.items()},
                            "true_normal_n": true or {}, "sensed_n": sensed or {}}}


@pytest.mark.unit
def test_shares_are_by_link_class_and_sum_to_one():
    rec = _record({"f0_proximal": (3.0, 4.0), "f1_proximal": (0.0, -5.0), "f0_distal": (0, 10)})
    assert lf.share_by_class(rec) == pytest.approx({"proximal": 0.5, "distal": 0.5})
    assert lf.share_by_class(_record({})) == {}
    assert [lf.link_class(n) for n in ("f2_distal", "palm", "f1_proximal", "x")] == \
        ["distal", "palm", "proximal", "other"]


@pytest.mark.unit
def test_summary_gives_shares_and_what_the_taxels_reported_of_the_true_force():
    recs = [_record({"f0_proximal": (9.0, 0.0), "f0_distal": (-1.0, 0.0)},
                    {"f0": 10.0, "f1": 10.0}, {"f0": 1.0, "f1": 1.0}),
            _record({"f0_proximal": (1.0, 0.0), "f0_distal": (-6.0, 0.0)},
                    {"f0": 4.0}, {"f0": 2.0, "f1": 0.0}),
            _record({})]  # nothing touched before the lift
    assert [lf.sensed_fraction(r) for r in recs] == [0.1, 0.5, None]
    s = lf.summarize({"A": recs})["conditions"]["A"]
    assert s["cells"] == 3 and s["median_sensed_fraction"] == pytest.approx(0.3)
    assert s["median_share"]["proximal"] == pytest.approx((0.9 + 1 / 7) / 2, abs=1e-3)
    assert s["median_true_normal_n"] == 4.0
    assert [row["sensed_fraction"] for row in s["by_cell"]] == [0.1, 0.5, None]


@pytest.mark.integration
def test_the_links_push_adds_up_to_what_the_mount_measures():
    rec = lf.trial_with_link_forces("open_loop_close", "cylinder_107", hand="ihy",
                                    offset=(0.02, 0.0, 0.0), seed=0, mount="fixed")
    got = rec["link_forces"]
    assert got["state"] != "lift" and got["links_n"], got
    # the mount's 20-sample median lags the instantaneous contact sum: within 15 %
    assert got["peak_n"] == pytest.approx(rec["max_planar_force_before_lift_n"], rel=0.15), got
    assert set(got["sensed_n"]) == {"f0", "f1", "f2"}, got
    assert sum(got["true_normal_n"].values()) > sum(got["sensed_n"].values()) > 0, got
