"""Where each finger first touches the object, and from which side (issue #13, ch5-tape).

§5.4.3's contact-relative close stops each finger "when it contacts an object"; whether that
stop holds the object depends on where the contact is. A fingertip that comes down on the top
of a flat object (the tape roll lying flat, 24 mm tall) stops there and then presses down on
it, where a stiff open-loop finger closes on and drags the object along. This diagnostic runs
ordinary trials (`trial.run_trial`, same protocol, same record) and adds to each record, per
finger, its first touch of the object: the time, the skill's state, the link, and the contact
normal's vertical part (ground truth, pybullet; the normal points from the object to the
finger, so near +1 is a finger resting on a top face, near 0 one on a side wall). It also adds
which fingers touched the object when the close began (the skill's first closing state) and
their normals.

Run over a preset's conditions, the first of each cell's seeds (the preset's own repeat 0):
    python -m grasp_nodes.experiments.first_touch ch5-tape --out DIR [--workers 2]
writes one sweep directory per condition (results like any sweep's, every record with
`first_touch`) and DIR/summary.json (`summarize`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from grasp_nodes.core.stats import wilson_interval
from grasp_nodes.experiments.cells import primary_success

# a contact whose normal rises at least this far (sin 30 deg) above horizontal comes from above:
# the finger rests on the object's top face or its top edge (fixed before any run)
FROM_ABOVE_NZ = 0.5
CLOSING_STATES = ("close", "regulate")  # the skills' first closing state (ihy_common)
MIN_FORCE_N = 0.01  # a pybullet contact point with less normal force is not a touch


class FirstTouch:
    """Per-tick watcher (`run_trial(watch=...)`) that keeps each finger's first touch."""

    def __init__(self) -> None:
        self.first: dict[str, dict] = {}
        self.at_close: dict[str, float] | None = None  # finger -> normal z, at the close's start

    def __call__(self, world, skill, _contacts=None) -> None:
        touching = self._touching(world)
        for finger, (link, nz) in touching.items():
            if finger not in self.first:
                self.first[finger] = {"t_s": round(world.now, 3), "state": skill.state,
                                      "link": link, "normal_z": round(nz, 3)}
        if self.at_close is None and skill.state in CLOSING_STATES:
            self.at_close = {f: round(nz, 3) for f, (_, nz) in sorted(touching.items())}

    @staticmethod
    def _touching(world) -> dict[str, tuple[str, float]]:
        """finger -> (link, largest normal z) of its contacts with the object now."""
        out: dict[str, tuple[str, float]] = {}
        for c in world.ground_truth.hand_object_contacts(MIN_FORCE_N):
            nz = float(c.normal[2])
            if c.finger and (c.finger not in out or nz > out[c.finger][1]):
                out[c.finger] = (c.link, nz)
        return out

    def as_dict(self) -> dict:
        return {"first": self.first, "at_close_start": self.at_close or {},
                "from_above_nz": FROM_ABOVE_NZ}


def trial_with_touches(skill: str, object_spec: str, **trial) -> dict:
    """`run_trial` with the record's `first_touch` (a sweep's trial function; run_trial's
    keywords)."""
    from grasp_nodes.experiments.trial import watched_trial  # the trial machinery: slow import

    return watched_trial(FirstTouch(), "first_touch", skill, object_spec, **trial)


def close_start_s(record: dict) -> float:
    """When the skill entered its first closing state (inf: it never closed)."""
    return min((t for t, state in record["state_trace"] if state in CLOSING_STATES),
               default=float("inf"))


def landed_from_above(record: dict) -> bool:
    """Some finger first touched the object from above before the close began (it came down
    on the top face or edge during the approach)."""
    start = close_start_s(record)
    return any(t["t_s"] < start and t["normal_z"] >= FROM_ABOVE_NZ
               for t in record["first_touch"]["first"].values())


def summarize(by_condition: dict[str, Iterable[dict]]) -> dict:
    """Per condition: cells held / not and primary grasps, split by whether a finger came down
    on the object from above before the close (`landed_from_above`); and the cells one
    condition holds and another does not, with how many of them landed from above in each."""
    out: dict = {"from_above_nz": FROM_ABOVE_NZ, "conditions": {}}
    held: dict[str, dict[tuple, bool]] = {}
    above: dict[str, dict[tuple, bool]] = {}
    sides = ("from above", "not from above")
    for label, records in by_condition.items():
        rows = sorted(records, key=_cell)
        # per cell: [x mm, y mm, yaw deg, outcome, primary grasp (cells.primary_success: held
        # with the contacts around the object, edge pinches apart, §5.4.3), landed on top]
        by_cell = [[*_cell(r), r["outcome"], bool(primary_success(r)), landed_from_above(r)]
                   for r in rows]
        held[label] = {_cell(r): bool(r["success"]) for r in rows}
        above[label] = {tuple(row[:3]): row[5] for row in by_cell}
        counts = {f"{h}, {side}": 0 for h in ("held", "failed") for side in sides}
        primary = dict.fromkeys(sides, 0)
        for row, r in zip(by_cell, rows, strict=True):
            side = sides[0] if row[5] else sides[1]
            counts[f"{'held' if r['success'] else 'failed'}, {side}"] += 1
            primary[side] += row[4]
        out["conditions"][label] = {
            "cells": len(rows), **counts,
            "held rate": {side: _rate(counts, side) for side in sides},
            "primary grasps": primary, "by_cell": by_cell}
    labels = list(by_condition)
    pairs = {}
    for a in labels:
        for b in labels:
            if a == b:
                continue
            only = sorted(c for c in held[a] if held[a][c] and not held[b].get(c, True))
            pairs[f"{a} holds, {b} does not"] = {
                "cells": [list(c) for c in only],
                f"{b} landed from above": sum(above[b][c] for c in only),
                f"{a} landed from above": sum(above[a][c] for c in only)}
    out["pairs"] = pairs
    return out


def report_lines(summary: dict, directions: Iterable[tuple[str, str, str]] = ()) -> list[str]:
    """REPORT.md's paragraph on a committed summary (experiments.report); `directions`: the
    preset's (better, worse, metric) pairs, whose disagreeing cells are broken down."""
    from grasp_nodes.experiments.presets import rate_text  # the report's rate format

    lines = [f"**Where the fingers first touched** (`first_touch.json`, "
             f"grasp_nodes/experiments/first_touch.py: the first seed of every cell, the "
             f"preset's own trials; from above = a contact normal at least "
             f"{math.degrees(math.asin(summary['from_above_nz'])):.0f}° above horizontal "
             f"before the close began):", ""]
    for label, c in summary["conditions"].items():
        above, other = (rate_text(r["held"], r["of"]) for r in c["held rate"].values())
        primary = c["primary grasps"]
        lines.append(f"- {label}: a finger came down on the object from above in "
                     f"{c['held rate']['from above']['of']} of {c['cells']} cells; held there "
                     f"{above}, elsewhere {other}; primary grasps (held with the contacts "
                     f"around the object) {primary['from above']} there and "
                     f"{primary['not from above']} elsewhere")
    for better, worse in dict.fromkeys((b, w) for b, w, _ in directions):  # once per pair
        pair = summary["pairs"].get(f"{worse} holds, {better} does not")
        if pair and pair["cells"]:
            lines.append(f"- cells {worse} holds and {better} does not: {len(pair['cells'])}; "
                         f"in {pair[f'{better} landed from above']} of them a {better} finger "
                         f"had come down on the object from above")
    return lines


def _rate(counts: dict[str, int], side: str) -> dict:
    """Held cells over all cells of one side, with its 95 % Wilson interval."""
    held, n = counts[f"held, {side}"], counts[f"held, {side}"] + counts[f"failed, {side}"]
    interval = wilson_interval(held, n)
    return {"held": held, "of": n,
            "interval": None if interval is None else [round(v, 3) for v in interval]}


def _cell(record: dict) -> tuple:
    """The record's offset as (x mm, y mm, yaw deg)."""
    dx, dy, dyaw = [*record["offset"], 0.0, 0.0, 0.0][:3]
    return round(dx * 1000), round(dy * 1000), round(math.degrees(dyaw))


def main(argv: list[str] | None = None) -> int:
    from grasp_nodes.experiments.presets import diagnostic_cli

    return diagnostic_cli(argv, __doc__.splitlines()[0], f"{__name__}:trial_with_touches",
                          summarize)


if __name__ == "__main__":
    raise SystemExit(main())
