"""REPORT.md from result files alone (fake results on the presets' own protocols), and
`grasp reproduce all` end to end with the fake trial function (resumable, report re-made)."""

from __future__ import annotations

import json
import math

import pytest

from experiments.fake_trials import fake_trial, inside_basin
from grasp_nodes.core.stats import wilson_interval
from grasp_nodes.experiments import presets, report
from grasp_nodes.experiments.sweep import SweepSpec, make_tasks, summarize


def _success(preset: str, label: str, dx: float, dy: float, dyaw: float) -> bool:
    """A made-up basin per condition, with the thesis' direction of every effect."""
    if preset.startswith("ch2"):
        scale = 1.5 if label == "reactive" else 1.0
        return inside_basin(dx / scale, dy / scale)
    if preset == "ch5-bottle":
        wrapped = abs((dyaw + math.pi) % (2 * math.pi) - math.pi)
        return wrapped <= math.radians(30) + 1e-9 if label == "stiff" else wrapped < 3.0
    if preset == "ch5-tape":  # everything held: the outer ring is in the basin
        return True
    if preset == "ch6-wrench":
        return abs(dx) <= 0.050 + 1e-9
    return True


FORCE = {"PD servo": 12.0, "tactile force control": 6.0, "contact-relative": 3.0}


def fake_results(spec: SweepSpec, preset: str, label: str) -> dict:
    trials = []
    for task in make_tasks(spec):
        t = fake_trial(spec.skill, spec.object_spec, spec.hand, task["offset"], task["seed"],
                       mount=spec.mount)
        t["success"] = _success(preset, label, *task["offset"])
        if label in FORCE:
            t["max_planar_force_n"] = FORCE[label] + 0.01 * task["grid_index"] \
                + 0.001 * task["repeat"]
        t.update({k: task[k] for k in ("trial_id", "grid_index", "repeat")})
        trials.append(t)
    return {"sweep": spec.to_dict(), "fingerprint": spec.fingerprint(),
            "summary": summarize(spec.grid, trials), "trials": trials}


def write_fake_preset(out, name: str, quick: bool, spec_of=None) -> None:
    """What presets.reproduce leaves in out/<name>, without running anything."""
    p = presets.get_preset(name)
    pdir = out / name
    for c in p.conditions:
        spec = (spec_of or presets.condition_spec)(c, quick)
        sub = pdir / presets._slug(c.label)
        sub.mkdir(parents=True)
        (sub / "results.json").write_text(json.dumps(fake_results(spec, name, c.label)))
    (pdir / "preset.json").write_text(json.dumps({"preset": name, "quick": quick}))
    (pdir / "comparison.png").write_bytes(b"png")  # the run's plot (not re-drawn)


def _section(text: str, name: str) -> str:
    start = text.index(f"(`{name}`)")
    nxt = text.find("\n## ", start)
    return text[start: nxt if nxt > 0 else None]


@pytest.mark.unit
def test_report_from_fake_results_on_the_thesis_protocols(tmp_path):
    for name in presets.PRESETS:
        if name != "ch2-block":  # left out: "not run yet"
            write_fake_preset(tmp_path, name, quick=False)
    path = report.write_report(tmp_path)
    text = path.read_text()
    assert path.name == "REPORT.md"
    for name, p in presets.PRESETS.items():
        sec = _section(text, name)
        assert p.quote in sec and p.source in sec  # the thesis' numbers and protocol, quoted
    assert "Not run yet" in _section(text, "ch2-block")

    cyl = _section(text, "ch2-cylinder")
    # protocol line from the results: x 0..150, y -80..80 at 10 mm, 3 seeds, 816 trials
    assert "feed-forward: x +0…+150 mm step 10 mm, y -80…+80 mm step 10 mm; 3 seed(s) per " \
           "cell, 816 trials" in cyl
    # feed-forward = the fake basin = exactly the thesis' region: all inside held, none outside
    res = json.loads((tmp_path / "ch2-cylinder/feed_forward/results.json").read_text())
    inside = [t for t in res["trials"] if inside_basin(*t["offset"])]
    k, n = len(inside), len(inside)
    lo, hi = wilson_interval(k, n)
    assert f"| feed-forward | {presets.rate_text(res['summary']['n_success'], 816)} " \
           f"| {k}/{n} = 100% [{lo:.0%}-{hi:.0%}] | 0/{816 - n} = 0% [" in cyl
    assert "reactive > feed-forward (success, 816 paired trials" in cyl
    assert "holds at 95 %" in cyl
    assert "![ch2-cylinder](ch2-cylinder/comparison.png)" in cyl
    assert "**Difference.**" in cyl and "lower edge" in cyl
    assert "successful grasps within the thesis' 3-5 N:" in cyl  # a rate with its interval

    bottle = _section(text, "ch5-bottle")
    assert "| +0° | 3/3 = 100% [" in bottle and "| -180° | 0/3 = 0% [" in bottle
    assert "compliant > stiff (success, 36 paired trials: only compliant 24, only stiff 0" \
           in bottle and "holds at 95 %" in bottle
    forces = _section(text, "ch5-forces")
    assert "contact-relative < PD servo (disturbance force, 27 paired trials, median " \
           "reduction +9.00 N" in forces
    assert forces.count("holds at 95 %") == 3
    tape = _section(text, "ch5-tape")
    assert "did not reach the edge of the graspable region" in tape
    assert "does not hold" in tape  # every condition held everything: no direction
    wrench = _section(text, "ch6-wrench")
    assert "| +50 mm | 2/2 = 100% [" in wrench and "| +60 mm | 0/2 = 0% [" in wrench

    # re-made from the same files: the same report (nothing is rerun, nothing random)
    assert report.write_report(tmp_path).read_text() == text


@pytest.mark.unit
def test_report_flags_results_that_are_not_the_protocol(tmp_path):
    def moved_grid(c, quick):  # someone narrowed the grid: reported, never silently compared
        spec = presets.condition_spec(c, quick)
        from grasp_nodes.experiments.grid import parse_grid

        return SweepSpec(spec.skill, spec.object_spec, parse_grid("-50:50:10"), spec.hand,
                         spec.seeds, spec.base_seed, spec.params, spec.mount)

    write_fake_preset(tmp_path, "ch6-wrench", quick=False, spec_of=moved_grid)
    text = report.build(tmp_path, ["ch6-wrench"])
    assert "**Warning:** the results of surface grasp were run with a sweep that is not this " \
           "preset's protocol" in text


@pytest.mark.unit
def test_report_draws_a_missing_plot_from_the_results(tmp_path):
    write_fake_preset(tmp_path, "ch6-wrench", quick=True)
    (tmp_path / "ch6-wrench" / "comparison.png").unlink()
    report.write_report(tmp_path, ["ch6-wrench"])
    assert (tmp_path / "ch6-wrench" / "comparison.png").stat().st_size > 1000


@pytest.mark.integration
def test_reproduce_all_quick_with_the_fake_trial_resumes(tmp_path, capsys):
    """`grasp reproduce all --quick` through the CLI (fake trials): every preset, REPORT.md;
    a second run reruns no trial; --report-only re-makes the report from the files."""
    from grasp_nodes.cli.main import main

    out = tmp_path / "all"
    argv = ["reproduce", "all", "--quick", "--out", str(out), "--trial-fn",
            "experiments.fake_trials:fake_trial", "--no-progress"]
    assert main(argv) == 0
    text = (out / "REPORT.md").read_text()
    assert "Not run yet" not in text
    assert all(f"(`{n}`)" in text for n in presets.PRESETS)
    logs = sorted(out.glob("*/*/trials.jsonl"))
    sizes = [p.stat().st_size for p in logs]
    assert len(logs) == sum(len(p.conditions) for p in presets.PRESETS.values())
    assert main(argv) == 0  # resumed: nothing appended
    assert [p.stat().st_size for p in logs] == sizes
    page = (out / "index.html").read_text()  # the same report as an offline page (#15)
    assert all(f"<code>{n}</code>)</h2>" in page for n in presets.PRESETS)
    (out / "REPORT.md").unlink()
    (out / "index.html").unlink()
    assert main(["reproduce", "all", "--report-only", "--out", str(out)]) == 0
    assert (out / "REPORT.md").read_text() == text
    assert (out / "index.html").read_text() == page
