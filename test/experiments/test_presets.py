"""Presets: the thesis experiments are all there, quick grids are coarse, the §6.3.1 bound."""

import json
import math

import pytest

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.experiments import presets


@pytest.mark.unit
def test_all_thesis_presets_exist_with_quick_grids():
    assert set(presets.PRESETS) == {"ch2-cylinder", "ch2-block", "ch5-bottle", "ch5-tape",
                                    "ch5-forces", "ch6-wrench"}
    for p in presets.PRESETS.values():
        for c in p.conditions:
            full, quick = presets.condition_spec(c, False), presets.condition_spec(c, True)
            assert quick.grid.size * quick.seeds < full.grid.size * full.seeds
    with pytest.raises(ConfigError, match="unknown preset"):
        presets.get_preset("ch7-anything")


def _axis(spec, name):
    a = getattr(spec.grid, name)
    return (round(a.values[0] * 1e3), round(a.values[-1] * 1e3), round(a.step * 1e3)) \
        if name != "yaw" else (round(math.degrees(a.values[0])),
                               round(math.degrees(a.values[-1])), round(math.degrees(a.step)))


# The thesis protocols, written out from the text (not from presets.py), so a preset's grid,
# rounds or seeds cannot move without this test failing (issue #13 part 1). Extents the text
# does not give follow the rule stated in presets.py: the published region + 20 mm + one step.
THESIS_PROTOCOL = {
    # §2.4 "10mm increments ... in the positive x ... and positive nd negative y directions";
    # §2.6 cylinder regions: FF +-80, -30...+50; reactive +-120, +-50 -> union x 120, y -50..50
    # -> x 0..150, y -80..80; recorded once per position -> 3 seeds
    ("ch2-cylinder", "feed-forward"): {"x": (0, 150, 10), "y": (-80, 80, 10), "seeds": 3},
    ("ch2-cylinder", "reactive"): {"x": (0, 150, 10), "y": (-80, 80, 10), "seeds": 3},
    # §2.6 block: FF +-90, -30...+40; reactive +-120, -160...+60 (§2.5: at 20 mm) -> union
    # x 120, y -160..60: 10 mm grid x 0..150, y -190..90; 20 mm grid x 0..160, y -200..100
    ("ch2-block", "feed-forward"): {"x": (0, 150, 10), "y": (-190, 90, 10), "seeds": 3},
    ("ch2-block", "reactive"): {"x": (0, 160, 20), "y": (-200, 100, 20), "seeds": 3},
    # §5.4.2 "rotated in 30 degrees increments around the vertical axis and 3 rounds"
    ("ch5-bottle", "stiff"): {"yaw": (-180, 150, 30), "seeds": 3},
    ("ch5-bottle", "compliant"): {"yaw": (-180, 150, 30), "seeds": 3},
    # §5.4.3 "in 2cm increments in both x and y direction" (edges: +-80 mm fixed in advance)
    ("ch5-tape", "stiff open-loop"): {"x": (-80, 80, 20), "y": (-80, 80, 20), "seeds": 3},
    ("ch5-tape", "compliant open-loop"): {"x": (-80, 80, 20), "y": (-80, 80, 20), "seeds": 3},
    ("ch5-tape", "compliant contact-relative"): {"x": (-80, 80, 20), "y": (-80, 80, 20),
                                                 "seeds": 3},
    ("ch5-tape", "compliant contact-relative as written"): {"x": (-80, 80, 20),
                                                            "y": (-80, 80, 20), "seeds": 3},
    # §5.4.4 a linear stage: one axis; range not in the text (+-40 mm at 10 mm)
    ("ch5-forces", "PD servo"): {"x": (-40, 40, 10), "seeds": 3},
    ("ch5-forces", "tactile force control"): {"x": (-40, 40, 10), "seeds": 3},
    ("ch5-forces", "contact-relative"): {"x": (-40, 40, 10), "seeds": 3},
    # Fig. 6.9 "Grasp success (out of two trials)"; computed +-65 mm + 20 + 10 -> +-100 mm
    ("ch6-wrench", "surface grasp"): {"x": (-100, 100, 10), "seeds": 2},
}


@pytest.mark.unit
def test_protocols_are_the_thesis():
    seen = set()
    for name, p in presets.PRESETS.items():
        assert p.source.count('"') >= 2, f"{name}: no quoted source sentence"
        assert p.quote and p.derived, name
        for c in p.conditions:
            want = THESIS_PROTOCOL[(name, c.label)]
            seen.add((name, c.label))
            spec = presets.condition_spec(c, False)
            assert spec.seeds == want["seeds"], (name, c.label)
            for axis in ("x", "y", "yaw"):
                if axis in want:
                    assert _axis(spec, axis) == want[axis], (name, c.label, axis)
                else:
                    assert getattr(spec.grid, axis).values == (0.0,), (name, c.label, axis)
            if name.startswith("ch2"):  # §2.4: symmetry in x assumed, +x swept and mirrored
                assert c.mirror_x and spec.mount is None  # the SDM protocol's F/T mount
    assert seen == set(THESIS_PROTOCOL)
    # the bottle: 12 orientations (§5.4.2: 360 / 30); every thesis-once cell has >= 3 seeds
    bottle = presets.condition_spec(presets.get_preset("ch5-bottle").conditions[0], False)
    assert bottle.grid.yaw.size == 12
    assert bottle.params == {"preshape": 0.0}  # "open-loop power grasps"


@pytest.mark.unit
def test_grid_edge_rule():
    assert presets.grid_edge(120, 10) == 150 and presets.grid_edge(-50, 10) == 80
    assert presets.grid_edge(160, 20) == 200 and presets.grid_edge(65, 10) == 100


@pytest.mark.unit
def test_wrench_bound_from_geometry():
    # catalog: allen wrench 114.5 mm long (§6.3.1); config/hands/ihy.yaml finger width 22 mm
    length = presets._object_length("allen_wrench")
    assert length == pytest.approx(0.1145)
    w = presets._ihy_cfg()["geometry"]["finger_width"]
    assert presets.wrench_basin_bound(length, w) == pytest.approx((0.1145 + w) / 2)


@pytest.mark.unit
def test_mass_range_uses_the_hand_model():
    soft, stiff = presets.hand_mass_range("ihy"), presets.hand_mass_range("ihy_stiff")
    assert stiff["k_tip_n_per_m"] > soft["k_tip_n_per_m"] > 0
    for r in (soft, stiff, presets.hand_mass_range("sdm")):
        nom = r["cases"]["nominal"]
        assert nom["m_max_kg"] == pytest.approx(2 * r["k_tip_n_per_m"] * 0.015 / 9.81)
        assert nom["ratio"] == pytest.approx(nom["m_max_kg"] / nom["m_min_kg"])
    # eq. 5.3 does not depend on k: same ratio for both stiffnesses, the masses scale with k
    assert soft["cases"]["nominal"]["ratio"] == pytest.approx(stiff["cases"]["nominal"]["ratio"])
    with pytest.raises(ConfigError):
        presets.hand_mass_range("robotiq")


@pytest.mark.unit
def test_ch5_forces_puts_the_cylinder_on_the_ft_mount():
    """§5.4.4: the 107 mm cylinder "mounted on a force-torque sensor"."""
    forces = presets.get_preset("ch5-forces")
    assert {c.mount for c in forces.conditions} == {"fixed"}
    assert {presets.condition_spec(c, True).mount for c in forces.conditions} == {"fixed"}
    tape = presets.get_preset("ch5-tape").conditions[0]
    assert tape.mount is None and presets.condition_spec(tape, True).mount is None
    block = presets.get_preset("ch2-block").conditions[0]  # SDM: fixed is its protocol's own
    assert presets.condition_spec(block, True).mount is None


@pytest.mark.integration
@pytest.mark.long(55)
def test_reproduce_ch5_forces_quick_reports_three_forces(tmp_path):
    import re

    from grasp_nodes.cli.main import main

    out = tmp_path / "ch5"
    main(["reproduce", "ch5-forces", "--quick", "--out", str(out)])
    report = (out / "report.md").read_text()
    print(report)
    m = re.search(r"Median disturbance force \(largest planar mount force before the lift\) "
                  r"over the offsets \(each the median of its seeds\): PD servo ([\d.]+) N, "
                  r"tactile force control ([\d.]+) N, contact-relative ([\d.]+) N", report)
    assert m, report
    pd, tactile, rel = map(float, m.groups())
    assert all(math.isfinite(v) and v > 0 for v in (pd, tactile, rel))
    assert "thesis: contact-relative < tactile force control < PD servo" in report


@pytest.mark.unit
def test_reactive_reach_note_quotes_the_skills_default():
    from grasp_nodes.core.skills.base import get_skill_class

    default = get_skill_class("reactive_align_grasp").PARAMS["overshoot_m"].default
    assert f"`overshoot_m` = {default * 1e3:.0f} mm" in presets.REACTIVE_REACH
    assert presets.get_preset("ch2-block").protocol_note == presets.REACTIVE_REACH


@pytest.mark.unit
def test_failures_list_their_reasons_only_when_few():
    trials = [{"outcome": "missed", "reason": "approach found no contact"}] * 3 + \
        [{"outcome": "missed", "reason": "sideways search 2 found no object edge"}] + \
        [{"outcome": "ejected", "reason": f"thrown out at {v:.2f} m/s"} for v in (1, 2, 3, 4)]
    assert presets._failures(trials) == ("missed 4 (approach found no contact 3; sideways "
                                         "search 2 found no object edge 1), ejected 4")


@pytest.mark.unit
def test_tape_as_written_is_the_same_close_without_the_geometry_rules():
    tape = {c.label: c for c in presets.get_preset("ch5-tape").conditions}
    ours, written = tape["compliant contact-relative"], tape[presets.TAPE_AS_WRITTEN]
    assert (written.skill, written.hand, written.object_spec) == (ours.skill, ours.hand,
                                                                  ours.object_spec)
    assert written.params == {"geometry_rules": 0.0} and ours.params == {}


def _count_held(trials_by_condition: dict) -> dict:
    return {"conditions": {label: sum(t["success"] for t in trials)
                           for label, trials in trials_by_condition.items()}}


@pytest.mark.unit
def test_a_diagnostic_runs_the_first_seed_of_every_cell_of_every_condition(tmp_path, capsys):
    out = tmp_path / "diag"
    assert presets.diagnostic_cli(["ch5-forces", "--out", str(out), "--workers", "1",
                                   "--start-method", "spawn"], "d",
                                  "experiments.fake_trials:fake_trial", _count_held) == 0
    got = json.loads((out / "summary.json").read_text())
    # ch5-forces: three conditions on x -40..40 at 10 mm; the fake basin holds all of it
    assert got == {"conditions": {"PD servo": 9, "tactile force control": 9,
                                  "contact-relative": 9}}
    trials = presets.sweep_conditions("ch5-forces", out, "experiments.fake_trials:fake_trial")
    assert {t["repeat"] for ts in trials.values() for t in ts} == {0}  # resumed, one seed
    assert "tactile force control" in capsys.readouterr().out
    assert presets.diagnostic_cli(["ch9-nothing", "--out", str(out)], "d",
                                  "experiments.fake_trials:fake_trial", _count_held) == 2
    assert "unknown preset 'ch9-nothing'" in capsys.readouterr().err
