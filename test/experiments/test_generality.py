"""`grasp generality`: statistics, offsets, pairing, determinism, resuming, the CLI end to end."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from grasp_nodes.cli.main import main
from grasp_nodes.core.object_classes import Basin, load_object_classes
from grasp_nodes.experiments import generality as gen

FAKE = "experiments.fake_generality_trials:fake_trial"
PAIRS = ("reactive_align_grasp", "feed_forward_grasp", "contact_relative_close",
         "open_loop_close")


def wilson_formula(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """The textbook Wilson score interval."""
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return centre - half, centre + half


# ----------------------------------------------------------------------------- unit


@pytest.mark.unit
@pytest.mark.parametrize("k, n", [(0, 1), (0, 10), (3, 10), (9, 10), (10, 10), (27, 30),
                                  (50, 100)])
def test_wilson_interval_matches_the_formula(k, n):
    lo, hi = gen.wilson_interval(k, n)
    assert (lo, hi) == pytest.approx(wilson_formula(k, n), abs=1e-12)
    assert 0.0 <= lo <= k / n <= hi <= 1.0
    assert gen.wilson_interval(0, 0) is None


@pytest.mark.unit
def test_mcnemar_is_the_exact_binomial_on_discordant_pairs():
    assert gen.mcnemar_p(0, 0) == 1.0
    assert gen.mcnemar_p(5, 0) == pytest.approx(2 * 0.5 ** 5)
    assert gen.mcnemar_p(3, 3) == pytest.approx(1.0)


@pytest.mark.unit
def test_offsets_stay_inside_the_basin_in_its_own_frame():
    rng = np.random.default_rng(0)
    box = Basin("b", "object", "box", (-0.04, 0.02), (-0.01, 0.03), (0.0, 0.0), "test")
    cross = Basin("c", "object", "cross", (-0.04, 0.02), (-0.04, 0.04), (0.0, 0.0), "test")
    hand = Basin("h", "hand", "box", (-0.14, 0.14), (-0.06, 0.07), (0.0, 0.0), "test")
    for _ in range(200):
        yaw = float(rng.uniform(-math.pi, math.pi))
        c, s = math.cos(yaw), math.sin(yaw)
        for basin in (box, cross):
            dx, dy, dyaw = gen.draw_offset(basin, rng, yaw)
            u, v = c * dx + s * dy, -s * dx + c * dy  # back into the object's frame
            assert basin.x[0] - 1e-5 <= u <= basin.x[1] + 1e-5 and dyaw == 0.0
            assert basin.y[0] - 1e-5 <= v <= basin.y[1] + 1e-5
            if basin.shape == "cross":
                assert min(abs(u), abs(v)) < 1e-5  # on one of the measured axes
        dx, dy, _ = gen.draw_offset(hand, rng, yaw)  # the trial's frame: not turned
        assert -0.14 <= dx <= 0.14 and -0.06 <= dy <= 0.07


@pytest.mark.unit
def test_compared_skills_get_the_same_objects_offsets_and_seeds(tmp_path):
    spec = gen.GeneralitySpec(PAIRS, 4, seed=2, trial_fn=FAKE)
    tasks = gen.make_tasks(spec, load_object_classes(), tmp_path)
    by = {(t["skill"], t["object_index"], t["condition"]): t for t in tasks}
    # an object whose computed basin is empty gets no offset trial (basin_rules)
    assert 4 * len(PAIRS) < len(tasks) <= 4 * 2 * len(PAIRS)
    for a, b in (PAIRS[:2], PAIRS[2:]):
        for i in range(4):
            for cond in gen.CONDITIONS:
                ta, tb = by.get((a, i, cond)), by.get((b, i, cond))
                assert (ta is None) == (tb is None) and (ta is not None or cond == "offset")
                if ta is not None:
                    assert (ta["object"], ta["offset"], ta["seed"]) == \
                        (tb["object"], tb["offset"], tb["seed"])
            assert by[(a, i, "nominal")]["offset"] == [0.0, 0.0, 0.0]
            if (a, i, "offset") in by:
                assert by[(a, i, "offset")]["offset"] != [0.0, 0.0, 0.0]
    # contact-relative and tactile share the class (same objects) but not the basin
    t2 = gen.make_tasks(gen.GeneralitySpec(("tactile_force_close",), 4, seed=2),
                        load_object_classes(), tmp_path)
    assert [t["object"] for t in t2] == [by[("contact_relative_close", t["object_index"],
                                             t["condition"])]["object"] for t in t2]


@pytest.mark.unit
@pytest.mark.parametrize("spec, error", [
    (gen.GeneralitySpec(("warp_grasp",), 2), "unknown skill"),
    (gen.GeneralitySpec(("exploration_stroke",), 2), "has no object class"),
    (gen.GeneralitySpec(("surface_grasp",), 0), "--n must be"),
])
def test_bad_specs_fail_before_anything_is_written(tmp_path, spec, error):
    with pytest.raises(Exception, match=error):
        gen.run_generality(spec, tmp_path / "out", progress=False)
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------------------------------- fake trials


def _run(out, skills=PAIRS[:2], n=3, seed=1, workers=2, start_method="forkserver", **kw):
    spec = gen.GeneralitySpec(tuple(skills), n, seed, trial_fn=FAKE)
    return gen.run_generality(spec, out, workers=workers, progress=False, plot=False,
                              start_method=start_method, **kw)


@pytest.mark.integration
def test_the_same_command_gives_the_same_numbers(tmp_path):
    """...on the local pool (spawn / forkserver, 1 or 2 workers) and on Dask."""
    a = _run(tmp_path / "a", n=2, workers=2, start_method="spawn")
    b = _run(tmp_path / "b", n=2, workers=1)
    d = _run(tmp_path / "d", n=2, workers=2, executor="dask")
    assert gen.comparable(a.results) == gen.comparable(b.results) == gen.comparable(d.results)
    s = a.results["summary"]
    # the fake's basins: reactive tolerates 120 mm, feed-forward 20 mm (fake_generality_trials)
    rf = s["comparisons"][0]["offset"]
    assert s["comparisons"][0]["a"] == "reactive_align_grasp" and s["comparisons"][0]["paired"]
    assert rf["a_beats_b"] and rf["only_b"] == 0 and rf["n"] == 2
    for skill in PAIRS[:2]:
        r = s["skills"][skill]
        assert r["nominal"]["n"] == r["offset"]["n"] == 2
        assert sum(r["all"]["failures"].values()) == 4 - r["all"]["successes"]
    c = _run(tmp_path / "c", n=2, seed=2)
    assert gen.comparable(c.results)["trials"] != gen.comparable(a.results)["trials"]


@pytest.mark.integration
def test_resume_reuses_finished_trials_also_for_a_larger_n(tmp_path):
    out = tmp_path / "g"
    first = _run(out, skills=PAIRS[2:3], n=3)
    assert (first.ran, first.resumed) == (6, 0)
    again = _run(out, skills=PAIRS[2:3], n=3)
    assert (again.ran, again.resumed) == (0, 6)
    assert gen.comparable(again.results) == gen.comparable(first.results)
    more = _run(out, skills=PAIRS[2:4], n=4)  # one more skill, one more object
    assert (more.ran, more.resumed) == (10, 6)
    assert gen.comparable(more.results)["trials"][:6] == gen.comparable(first.results)["trials"]
    with pytest.raises(gen.GeneralityError, match="different generality run"):
        _run(out, skills=PAIRS[2:3], n=3, seed=9)


@pytest.mark.integration
def test_cli_bad_input_is_one_line_exit_2(tmp_path, capsys):
    out = tmp_path / "never"
    for argv, needle in ((["warp_grasp"], "unknown skill"), (["surface_grasp", "--n", "0"],
                                                              "--n must be")):
        code = main(["generality", *argv, "--out", str(out), "--no-progress"])
        err = capsys.readouterr().err
        assert code == 2 and len(err.strip().splitlines()) == 1 and needle in err
    assert not out.exists()


# ----------------------------------------------------------------------------- simulation


@pytest.mark.integration
def test_cli_end_to_end_with_the_simulator(tmp_path, capsys):
    """N = 2 objects of the SDM class, feed-forward grasp (the cheapest trial), real run_trial."""
    out = tmp_path / "g"
    code = main(["generality", "feed_forward_grasp", "--n", "2", "--seed", "0", "--workers",
                 "2", "--out", str(out), "--no-progress"])
    stdout = capsys.readouterr().out
    assert code == 0
    res = json.loads((out / "results.json").read_text())
    trials = res["trials"]
    assert len(trials) == 4 and {t["condition"] for t in trials} == set(gen.CONDITIONS)
    assert all(t["hand"] == "sdm" and t["skill_outcome"] for t in trials)
    s = res["summary"]["skills"]["feed_forward_grasp"]
    assert s["nominal"]["n"] == 2 and s["offset"]["n"] == 2
    assert s["all"]["successes"] + sum(s["all"]["failures"].values()) == 4
    assert (out / "generality.png").stat().st_size > 0 and (out / "summary.md").exists()
    assert "feed_forward_grasp (sdm_grasper): nominal" in stdout
    kinds = {t["object_info"]["kind"] for t in trials}
    assert len(kinds) == 2  # stratified: two objects, two shapes


def test_the_thesis_direction_holds_only_with_significance():
    """The right sign at p 1.0 (session 8's 3 vs 2 discordant pairs) is not 'as the thesis'."""
    def cmp(only_a: int, only_b: int, ra: float, rb: float) -> dict:
        return {"a_beats_b": ra > rb, "mcnemar_p": gen.mcnemar_p(only_a, only_b)}

    assert gen.verdict(cmp(3, 2, 0.88, 0.85)).startswith("the thesis' sign, not significant")
    assert gen.verdict(cmp(14, 0, 0.93, 0.47)) == "as the thesis (p < 0.05)"
    assert gen.verdict(cmp(2, 5, 0.77, 0.85)) == "NOT as the thesis"
