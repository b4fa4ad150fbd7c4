"""Presets: the thesis experiments are all there, quick grids are coarse, the §6.3.1 bound."""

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


@pytest.mark.unit
def test_thesis_grids():
    cyl = presets.get_preset("ch2-cylinder").conditions[0]
    assert presets.condition_spec(cyl, False).grid.x.step == pytest.approx(0.010)  # §2.4
    bottle = presets.get_preset("ch5-bottle").conditions[0]
    spec = presets.condition_spec(bottle, False)
    assert spec.grid.yaw.size == 12 and spec.seeds == 3  # §5.4.2: 30° steps, 3 rounds
    assert spec.grid.yaw.step == pytest.approx(math.radians(30))
    tape = presets.get_preset("ch5-tape").conditions[0]
    assert presets.condition_spec(tape, False).grid.x.step == pytest.approx(0.020)  # §5.4.3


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
def test_reproduce_ch5_forces_quick_reports_three_forces(tmp_path):
    import re

    from grasp_nodes.cli.main import main

    out = tmp_path / "ch5"
    main(["reproduce", "ch5-forces", "--quick", "--out", str(out)])
    report = (out / "report.md").read_text()
    print(report)
    m = re.search(r"Median disturbance force over all trials: PD servo ([\d.]+) N, tactile "
                  r"force control ([\d.]+) N, contact-relative ([\d.]+) N", report)
    assert m, report
    pd, tactile, rel = map(float, m.groups())
    assert all(math.isfinite(v) and v > 0 for v in (pd, tactile, rel))
    assert "thesis: contact-relative < tactile force control < PD servo" in report
