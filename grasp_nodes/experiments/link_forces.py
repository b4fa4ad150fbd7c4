"""Which hand links carry the disturbance force on a mounted object (issue #13, ch5-forces).

§5.4.4 compares the planar force the closing hand puts on the 107 mm cylinder on the F/T
mount, and explains the contact-relative controller's lower force by "better handling of blind
spots": contacts the taxels do not see. This diagnostic runs ordinary trials
(`trial.run_trial`, same protocol, same record) and adds to each record the hand's planar
force on the object, from pybullet's contact points (normal and friction, ground truth),
split by link at the tick where the total was largest before the lift; and at that tick, per
finger, the true normal force of its contacts beside the force its taxels reported to the skill
(the detector's per-link force, `ihy_common.finger_force`): what the taxels do not report is
in their blind spots or past their range (§5.2-5.3). The mount's filtered reading (the trial's
`max_planar_force_before_lift_n`) lags the instantaneous sum a little.

Run over a preset's conditions, the first of each cell's seeds (the preset's own repeat 0):
    python -m grasp_nodes.experiments.link_forces ch5-forces --out DIR [--workers 2]
writes one sweep directory per condition and DIR/summary.json (`summarize`).
"""

from __future__ import annotations

import statistics
from collections.abc import Iterable

import numpy as np

LIFT_STATE = "lift"  # ihy_common: the close is over (phase_force.LIFT_STATE)


class LinkForces:
    """Per-tick watcher (`run_trial(watch=...)`): the planar force of each hand link on the
    object at the tick of the largest total before the lift."""

    def __init__(self) -> None:
        self.peak_n = 0.0
        self.at_peak: dict = {}
        self._lifted = False

    def __call__(self, world, skill, contacts) -> None:
        self._lifted = self._lifted or skill.state == LIFT_STATE
        if self._lifted:
            return
        per_link = self._planar_by_link(world)
        total = float(np.linalg.norm(sum(per_link.values(), np.zeros(2))))
        if total > self.peak_n:
            self.peak_n = total
            self.at_peak = {"t_s": round(world.now, 3), "state": skill.state,
                            "links_n": {k: [round(float(v[0]), 2), round(float(v[1]), 2)]
                                        for k, v in sorted(per_link.items())},
                            **self._sensed_vs_true(world, skill.hand, contacts)}

    @staticmethod
    def _sensed_vs_true(world, hand, contacts) -> dict:
        """Per finger: the true normal force on its links and what its taxels reported."""
        from grasp_nodes.core.skills.ihy_common import finger_force  # the skills' own sum

        true: dict[str, float] = {}
        for link, f in world.ground_truth.contact_forces().items():
            finger = hand.link(link).finger
            if finger:
                true[finger] = true.get(finger, 0.0) + f
        return {"true_normal_n": {f: round(v, 2) for f, v in sorted(true.items())},
                "sensed_n": {f: round(finger_force(hand, contacts, f), 2)
                             for f in hand.fingers}}

    @staticmethod
    def _planar_by_link(world) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        for c in world.ground_truth.hand_object_contacts():
            out[c.link] = out.get(c.link, np.zeros(2)) + c.force_on_object_n[:2]
        return out

    def as_dict(self) -> dict:
        return {"peak_n": round(self.peak_n, 2), **self.at_peak}


def trial_with_link_forces(skill: str, object_spec: str, **trial) -> dict:
    """`run_trial` with the record's `link_forces` (a sweep's trial function; run_trial's
    keywords)."""
    from grasp_nodes.experiments.trial import watched_trial  # the trial machinery: slow import

    return watched_trial(LinkForces(), "link_forces", skill, object_spec, **trial)


def link_class(name: str) -> str:
    """'proximal' | 'distal' | 'palm' | 'other' from a link name (f0_proximal, palm, ...)."""
    for cls in ("proximal", "distal", "palm"):
        if name.endswith(cls):
            return cls
    return "other"


def share_by_class(record: dict) -> dict[str, float]:
    """Each link class' share of the summed link-force magnitudes at the peak (0..1)."""
    mags: dict[str, float] = {}
    for name, (fx, fy) in record["link_forces"].get("links_n", {}).items():
        mags[link_class(name)] = mags.get(link_class(name), 0.0) + float(np.hypot(fx, fy))
    total = sum(mags.values())
    return {k: v / total for k, v in sorted(mags.items())} if total > 0 else {}


def sensed_fraction(record: dict) -> float | None:
    """What the taxels reported of the fingers' true normal force at the peak (None: none)."""
    lf = record["link_forces"]
    true = sum(lf.get("true_normal_n", {}).values())
    return sum(lf.get("sensed_n", {}).values()) / true if true > 0 else None


def summarize(by_condition: dict[str, Iterable[dict]]) -> dict:
    """Per condition: the median peak, the median share of each link class, and the median
    fraction of the fingers' true normal force their taxels reported at the peak."""
    out: dict = {"conditions": {}}
    for label, records in by_condition.items():
        rows = list(records)
        shares: dict[str, list[float]] = {}
        classes = sorted({c for r in rows for c in share_by_class(r)})
        for share in filter(None, map(share_by_class, rows)):  # cells with a force
            for cls in classes:  # a class a cell's peak did not load counts as 0 there
                shares.setdefault(cls, []).append(share.get(cls, 0.0))
        seen = [f for f in map(sensed_fraction, rows) if f is not None]
        out["conditions"][label] = {
            "cells": len(rows),
            "median_peak_n": _median([r["link_forces"]["peak_n"] for r in rows]),
            "median_share": {k: _median(v) for k, v in sorted(shares.items())},
            "median_sensed_fraction": _median(seen),
            "median_true_normal_n": _median([sum(r["link_forces"].get("true_normal_n", {})
                                                 .values()) for r in rows]),
            "by_cell": [_cell_row(r) for r in sorted(rows, key=lambda r: r["offset"])]}
    return out


def report_lines(summary: dict, directions: Iterable[tuple[str, str, str]] = ()) -> list[str]:
    """REPORT.md's paragraph on a committed summary (experiments.report)."""
    lines = ["**Which links carry the force** (`link_forces.json`, grasp_nodes/experiments/"
             "link_forces.py: the first seed of every cell, the preset's own trials; at the "
             "tick of the largest planar force on the object before the lift, from pybullet's "
             "contacts, beside what the fingers' taxels reported to the skill), medians over "
             "the cells:", ""]
    for label, c in summary["conditions"].items():
        shares = ", ".join(f"{k} {100 * v:.0f}%" for k, v in c["median_share"].items())
        top = max(c["by_cell"], key=lambda r: max(r["true_normal_n"].values(), default=0.0))
        finger = max(top["true_normal_n"], key=top["true_normal_n"].get)
        lines.append(
            f"- {label}: planar force {c['median_peak_n']:.1f} N; the fingers' true normal "
            f"force {c['median_true_normal_n']:.0f} N, of which the taxels reported "
            f"{100 * c['median_sensed_fraction']:.0f}%; the link forces by link class: {shares}. "
            f"Largest: {finger} {top['true_normal_n'][finger]:.0f} N at x "
            f"{top['offset_mm'][0]:+d} mm, its taxels reading {top['sensed_n'][finger]:.1f} N")
    return lines


def _cell_row(record: dict) -> dict:
    lf, fraction = record["link_forces"], sensed_fraction(record)
    return {"offset_mm": [round(v * 1000) for v in record["offset"][:2]],
            "outcome": record["outcome"], "peak_n": lf["peak_n"], "state": lf.get("state"),
            "true_normal_n": lf.get("true_normal_n", {}), "sensed_n": lf.get("sensed_n", {}),
            "sensed_fraction": None if fraction is None else round(fraction, 3),
            "share": {k: round(v, 3) for k, v in share_by_class(record).items()}}


def _median(values: list[float]) -> float | None:
    return round(statistics.median(values), 3) if values else None


def main(argv: list[str] | None = None) -> int:
    from grasp_nodes.experiments.presets import diagnostic_cli

    return diagnostic_cli(argv, __doc__.splitlines()[0], f"{__name__}:trial_with_link_forces",
                          summarize)


if __name__ == "__main__":
    raise SystemExit(main())
