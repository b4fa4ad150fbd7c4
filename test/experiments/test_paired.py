"""Paired comparisons on hand-made trial records (no simulation): McNemar on final and
primary-grasp success, Wilcoxon signed-rank on the displacement before the lift, their ties
and no-discordant cases, the generality summary's pairs, and the close-displacement watcher."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from grasp_nodes.core.object_classes import load_object_classes
from grasp_nodes.experiments import generality as gen
from grasp_nodes.experiments import paired
from grasp_nodes.experiments.cells import primary_success
from grasp_nodes.experiments.close_displacement import CloseDisplacement, lift_begun

pytestmark = pytest.mark.unit

CR, OLC = "contact_relative_close", "open_loop_close"


def rec(success: bool, encloses: bool | None = True, disp: float | None = 0.0, **kw) -> dict:
    """A trial record with what the paired measures read (encloses None: an unheld trial,
    as the judge records it when nothing touches the object)."""
    return {"success": success, "encloses": encloses, "close_displacement_m": disp, **kw}


def test_primary_success_is_the_ch5_tape_predicate():
    assert primary_success(rec(True, True)) is True
    assert primary_success(rec(True, None)) is True  # held, nothing said against it
    assert primary_success(rec(True, False)) is False  # an edge pinch
    assert primary_success(rec(False, True)) is False
    assert primary_success({"success": True}) is None  # recorded before the judge said


def test_mcnemar_counts_only_discordant_pairs_and_its_exact_p():
    pairs = [(rec(True), rec(False))] * 6 + [(rec(True), rec(True))] * 10 + \
        [(rec(False), rec(False))] * 3
    m = paired.compare_binary(pairs, "success")
    assert (m["n"], m["k_a"], m["k_b"], m["only_a"], m["only_b"]) == (19, 16, 10, 6, 0)
    assert m["p"] == pytest.approx(2 * 0.5 ** 6) and m["a_better"] is True
    assert paired.measure_verdict(m, thesis=True) == "as the thesis (p < 0.05)"
    lo, hi = m["wilson95_a"]
    assert lo < 16 / 19 < hi


def test_no_discordant_pair_is_p_one_and_no_direction():
    pairs = [(rec(True), rec(True))] * 5 + [(rec(False), rec(False))] * 2
    m = paired.compare_binary(pairs, "success")
    assert (m["only_a"], m["only_b"], m["p"], m["a_better"]) == (0, 0, 1.0, None)
    assert paired.measure_verdict(m, thesis=True) == "NOT as the thesis (no difference)"
    assert paired.measure_verdict(m, thesis=False).startswith("no thesis claim; no difference")
    assert paired.measure_verdict({**m, "a_better": False, "p": 0.01}, thesis=False,
                                  b="olc") == "no thesis claim; olc better (p < 0.05)"


def test_primary_success_turns_an_edge_pinch_into_a_failure_and_drops_unjudged_pairs():
    # both held; b held by an edge pinch in 3 pairs: final success ties, the primary grasp not
    pairs = [(rec(True, True), rec(True, False))] * 3 + [(rec(True), rec(True))] * 4
    pairs.append(({"success": True}, rec(True)))  # a record without `encloses`
    assert paired.compare_binary(pairs, "success")["n"] == 8
    m = paired.compare_binary(pairs, "primary_success")
    assert (m["n"], m["only_a"], m["only_b"]) == (7, 3, 0)
    assert m["p"] == pytest.approx(0.25)
    assert paired.measure_verdict(m, thesis=True).startswith("the thesis' sign, not signif")


def test_signed_rank_on_displacement_zero_differences_dropped():
    # d = b - a: two ties (dropped), six positive differences -> exact two-sided 2/64
    a = [0.010, 0.020, 0.001, 0.002, 0.003, 0.004, 0.005, 0.006]
    b = [0.010, 0.020, 0.002, 0.004, 0.006, 0.008, 0.010, 0.012]
    m = paired.compare_displacement([(rec(True, disp=x), rec(True, disp=y))
                                     for x, y in zip(a, b, strict=True)])
    assert (m["n"], m["n_nonzero"], m["a_less"], m["b_less"]) == (8, 6, 6, 0)
    assert m["p"] == pytest.approx(2 / 64) and m["a_better"] is True
    assert m["median_b_minus_a_m"] == pytest.approx(0.0025)
    assert paired.measure_verdict(m, thesis=True) == "as the thesis (p < 0.05)"


def test_signed_rank_hand_computed_with_one_negative_and_with_tied_ranks():
    # d = 1, 2, 3, -4, 5, 6 mm: T- = 4; subsets of 1..6 summing to <= 4: 7 -> p = 2 * 7 / 64
    d = [1, 2, 3, -4, 5, 6]
    pairs = [(rec(True, disp=0.01), rec(True, disp=0.01 + v * 1e-3)) for v in d]
    m = paired.compare_displacement(pairs)
    assert m["p"] == pytest.approx(14 / 64) and m["a_better"] is True
    assert paired.measure_verdict(m, thesis=True).startswith("the thesis' sign")
    # all six differences equal (tied ranks), the other way round: b moved it less
    same = [(rec(True, disp=0.02), rec(True, disp=0.01))] * 6
    m = paired.compare_displacement(same)
    assert m["p"] == pytest.approx(2 / 64) and m["a_better"] is False
    assert paired.measure_verdict(m, thesis=True) == "NOT as the thesis (the other way, p < 0.05)"


def test_displacement_all_ties_missing_values_and_no_pairs():
    m = paired.compare_displacement([(rec(True, disp=0.003), rec(False, disp=0.003))] * 4)
    assert (m["n"], m["n_nonzero"], m["p"], m["a_better"]) == (4, 0, 1.0, None)
    m = paired.compare_displacement([(rec(True, disp=None), rec(True, disp=0.01)),
                                     (rec(True, disp=float("nan")), rec(True, disp=0.01))])
    assert m["n"] == 0 and m["p"] == 1.0 and m["median_a_m"] is None
    assert paired.measure_verdict(m, thesis=True).startswith("not measured")
    assert paired.measure_text(m, "a", "b").endswith("n 0")


def _trial(skill: str, index: int, cond: str, **kw) -> dict:
    return {"skill": skill, "object_index": index, "condition": cond, **rec(**kw)}


def test_generality_compares_every_measure_per_condition_in_the_thesis_order():
    catalog = load_object_classes()
    by_skill = {
        CR: [_trial(CR, i, "offset", success=True, disp=0.002) for i in range(6)]
        + [_trial(CR, i, "nominal", success=True, disp=0.001) for i in range(6)],
        OLC: [_trial(OLC, i, "offset", success=i < 5, encloses=i % 2 == 0, disp=0.02 + i * 1e-3)
              for i in range(6)]
        + [_trial(OLC, i, "nominal", success=True, disp=0.001) for i in range(6)],
    }
    pairs = gen.comparison_pairs((OLC, CR), catalog)
    assert pairs[0][:2] == (CR, OLC) and pairs[0][2]  # the thesis' order, its quote
    c = gen.compare(*pairs[0], by_skill, catalog)
    assert c["paired"] and set(c["offset"]["measures"]) == set(paired.MEASURES)
    off = c["offset"]["measures"]
    assert (off["success"]["only_a"], off["success"]["only_b"]) == (1, 0)
    assert (off["primary_success"]["only_a"], off["primary_success"]["only_b"]) == (3, 0)
    assert off["close_displacement"]["p"] == pytest.approx(2 / 64)
    assert off["close_displacement"]["verdict"] == "as the thesis (p < 0.05)"
    nom = c["nominal"]["measures"]
    assert nom["close_displacement"]["a_better"] is None and nom["success"]["p"] == 1.0
    assert nom["success"]["verdict"].startswith("no thesis claim")  # a control
    # the old fields (bench_generality) are the final-success measure's
    assert c["offset"]["mcnemar_p"] == off["success"]["p"] and c["offset"]["a_beats_b"]
    lines = gen.summary_lines({"summary": {"skills": {}, "comparisons": [c]}})
    assert len(lines) == 2 * len(paired.MEASURES)
    assert lines[2].startswith(f"{CR} vs {OLC} at offsets, object displacement before the "
                               "lift: median 2.0 vs 22.5 mm over 6 pairs")


def test_the_sdm_pair_claims_success_only_not_the_close_displacement():
    """§2.6 compares the SDM skills' success basins; how far the hand moves the object is
    §5.4.3's measure, so for reactive vs feed-forward it is reported without a thesis claim."""
    ra, ff = "reactive_align_grasp", "feed_forward_grasp"
    catalog = load_object_classes()
    by_skill = {ra: [_trial(ra, i, "offset", success=True, disp=0.0) for i in range(6)],
                ff: [_trial(ff, i, "offset", success=i < 2, disp=0.0) for i in range(6)]}
    c = gen.compare(*gen.comparison_pairs((ra, ff), catalog)[0], by_skill, catalog)
    off = c["offset"]["measures"]
    assert off["success"]["verdict"].startswith("the thesis' sign")  # 4 vs 0: p 0.125
    assert off["close_displacement"]["verdict"].startswith("no thesis claim; no difference")
    assert off["primary_success"]["verdict"].startswith("no thesis claim")


def test_pairs_without_a_thesis_claim_are_those_sharing_class_and_basin():
    catalog = load_object_classes()
    skills = tuple(catalog.skills)
    pairs = gen.comparison_pairs(skills, catalog)
    thesis = [(a, b) for a, b, why in pairs if why]
    assert thesis == [(a, b) for a, b, _ in gen.COMPARISONS]
    for a, b, why in pairs:
        assert why or gen.shares_trials(a, b, catalog)
    others = {frozenset((a, b)) for a, b, why in pairs if not why}
    for i, a in enumerate(skills):
        for b in skills[i + 1:]:
            if gen.shares_trials(a, b, catalog) and (a, b) not in thesis and (b, a) not in thesis:
                assert frozenset((a, b)) in others


class Poses:
    """object_pose() stand-in: replays planar positions (x, y) tick by tick."""

    def __init__(self, xy: list[tuple[float, float] | None]) -> None:
        self.xy, self.i = xy, 0

    def __call__(self):
        p = self.xy[min(self.i, len(self.xy) - 1)]
        return None if p is None else [p[0], p[1], 0.02, 0.0, 0.0, 0.0]


def test_close_displacement_is_taken_on_the_lift_s_first_tick():
    poses = Poses([(0.0, 0.0), (0.0, 0.0), (0.003, 0.004), (0.006, 0.008), (0.0, 0.005),
                   (0.1, 0.1)])
    c = CloseDisplacement(poses)
    for state in ("move_to_target", "close", "close", "lift", "lift"):
        poses.i += 1
        c.observe(SimpleNamespace(state=state))
    c.finish()
    assert c.measured_at == "lift" and c.at_lift_m == pytest.approx(0.005)
    assert c.max_before_lift_m == pytest.approx(0.010)  # the push it recovered from
    assert c.as_dict()["close_displacement_at"] == "lift"


def test_close_displacement_sdm_lift_phase_never_lifted_and_no_object():
    sdm = SimpleNamespace(state="close_and_lift", grasp=SimpleNamespace(phase="close"))
    assert not lift_begun(sdm)
    sdm.grasp.phase = "lift"
    assert lift_begun(sdm) and lift_begun(SimpleNamespace(state="lift"))
    poses = Poses([(0.0, 0.0), (0.03, 0.04)])
    c = CloseDisplacement(poses)
    poses.i = 1
    c.observe(SimpleNamespace(state="close"))
    c.finish()  # aborted in the close: measured at the skill's end
    assert (c.measured_at, c.at_lift_m) == ("skill_end", pytest.approx(0.05))
    none = CloseDisplacement(Poses([None]))
    none.observe(SimpleNamespace(state="lift"))
    none.finish()
    assert none.as_dict()["close_displacement_m"] is None
    assert set(CloseDisplacement.unmeasured()) == set(none.as_dict())
