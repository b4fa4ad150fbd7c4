"""Object classes as data (config/object_classes.yaml): validation, `admits`, the refusal hook."""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest
import yaml

from grasp_nodes.core import object_classes as oc
from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.hand_port import HandInfo, SensorBatch
from grasp_nodes.core.perception import ObjectEstimate
from grasp_nodes.core.skills import SKILLS, SkillRequest, make_skill
from grasp_nodes.core.skills.runner import run_skill

pytestmark = pytest.mark.unit

RECT = 1.155  # perceived equivalent-ellipse axis / side of a rectangle (perception.py)
CONFIG = oc.DEFAULT_PATH.parent
GRASP_SKILLS = sorted(set(SKILLS) - {"exploration_stroke"})  # the mapper's stroke grasps nothing


def doc() -> dict:
    return yaml.safe_load(oc.DEFAULT_PATH.read_text())


def estimate(length: float, width: float, height: float = math.nan, yaw: float = 0.0,
             factor: float = RECT, **kw) -> ObjectEstimate:
    """What perception reports for a length x width footprint (its equivalent ellipse)."""
    return ObjectEstimate((0.0, 0.0), yaw, factor * length, factor * width,
                          height_m=height, **kw)


# ----------------------------------------------------------------------------- the data


def test_every_grasp_skill_has_a_class_for_a_hand_it_runs_on():
    catalog = oc.load_object_classes()
    assert sorted(catalog.skills) == GRASP_SKILLS
    for name in GRASP_SKILLS:
        cls = catalog.for_skill(name)
        assert SKILLS[name].supports(cls.hand), name
        assert catalog.basin_for_skill(name).source
    assert oc.class_for_skill("exploration_stroke") is None


def test_numbers_taken_from_other_config_files_still_match_them():
    ihy = yaml.safe_load((CONFIG / "hands" / "ihy.yaml").read_text())["geometry"]
    sdm = yaml.safe_load((CONFIG / "hands" / "sdm.yaml").read_text())["mechanics"]
    catalog = oc.load_object_classes()
    assert catalog.classes["surface"].width.lo == ihy["finger_width"]  # §6.3.2
    assert catalog.classes["pinch"].width.hi == ihy["finger_width"]
    assert catalog.classes["surface"].height.hi == pytest.approx(
        ihy["proximal_length"] + ihy["distal_length"])
    assert catalog.classes["sdm_grasper"].across.hi == sdm["grasper_width_m"]  # §2.6
    # the SDM palm, centred on the object's mid-height, must clear the table
    assert catalog.classes["sdm_grasper"].height.lo >= sdm["finger_spacing_z_m"] + \
        sdm["link_height_m"]
    from grasp_nodes.experiments.presets import hand_mass_range

    m_max = hand_mass_range("ihy")["cases"]["nominal"]["m_max_kg"]  # §5.2 eq. 5.1
    assert catalog.classes["open_hand"].mass.hi == pytest.approx(m_max, abs=0.01)


def test_each_template_object_is_inside_its_own_class():
    """(extents from config/objects.yaml and the skills' template specs)"""
    catalog = oc.load_object_classes()
    templates = {  # length, width, height, mass, mu
        "surface_grasp": (0.1145, 0.0335, 0.029, 0.20, 0.4),  # allen wrench
        "pinch_grasp": (0.016, 0.016, 0.03, 0.02, 0.5),
        "contact_relative_close": (0.115, 0.115, 0.024, 0.10, 0.6),  # tape roll
        "fingerwalk": (0.10, 0.04, 0.04, 0.10, 0.5),  # tool handle, lying
        "reactive_align_grasp": (0.089, 0.038, 0.15, 0.28, 0.5),  # wood block, 89 mm across
        "feed_forward_grasp": (0.048, 0.048, 0.15, 0.11, 0.5),  # pvc tube
    }
    for skill, (length, width, height, mass, mu) in templates.items():
        cls = catalog.for_skill(skill)
        inside = cls.contains(width, length, height, mass, mu, across=length)
        assert inside, (skill, inside.reasons)
        assert cls.admits(estimate(length, width, height)), skill


@pytest.mark.parametrize("edit, needle", [
    (lambda d: d["classes"]["surface"]["width_m"].pop("source"), "classes.surface.width_m"),
    (lambda d: d["classes"]["pinch"]["height_m"].update(value=[0.05, 0.01]), "lo 0.05 > hi"),
    (lambda d: d["classes"]["pinch"]["height_m"].update(value=[0.0, 0.01]), "must be > 0"),
    (lambda d: d["classes"]["pinch"]["length_m"].update(value=[0.01, "x"]), "finite number"),
    (lambda d: d["classes"]["pinch"]["shapes"].append("teapot"), "classes.pinch.shapes"),
    (lambda d: d["classes"]["pinch"].update(grasp="precision"), "no payload"),
    (lambda d: d["classes"]["pinch"].update(hand="claw"), "no payload"),
    (lambda d: d["classes"]["pinch"]["height_m"].update(value=[0.03, 0.045]),
     "shape 'sphere' needs width = length = height"),
    (lambda d: d["classes"]["surface"].pop("compounds"), "needs a 'compounds' list"),
    (lambda d: d["basins"]["ch2_reactive"].update(x_m=[0.01, 0.04]), "contains the nominal"),
    (lambda d: d["basins"]["ch2_reactive"].update(frame="object"), "basin frame"),
    (lambda d: d["basins"]["surface_straddle"].update(frame="object"), "'grasp' frame"),
    (lambda d: d["basins"]["surface_straddle"].update(rule="guess"), "basins.surface_straddle"),
    (lambda d: d["skills"]["reactive_align_grasp"].update(basin="surface_straddle"),
     "basin frame"),
    (lambda d: d["skills"]["pinch_grasp"].update({"class": "nope"}), "skills.pinch_grasp"),
    (lambda d: d["hands"]["ihy"]["payload_kg"]["fingertip"].update(value=-1), "must be > 0"),
    (lambda d: d["defaults"]["mu"].update(value=[-0.1, 0.9]), "mu must be >= 0"),
    (lambda d: d["perception"]["tolerance"].update(value=1.5), "tolerance must be"),
    (lambda d: d.pop("classes"), "classes: expected a mapping"),
])
def test_a_bad_class_file_names_the_field(edit, needle):
    d = copy.deepcopy(doc())
    edit(d)
    with pytest.raises(ConfigError) as err:
        oc.parse_object_classes(d)
    assert needle in str(err.value)


def test_unreadable_class_file_is_a_config_error(tmp_path):
    bad = tmp_path / "c.yaml"
    bad.write_text("classes: [unclosed")
    with pytest.raises(ConfigError, match="cannot read object classes"):
        oc.load_object_classes(bad)
    with pytest.raises(ConfigError, match="cannot read"):
        oc.load_object_classes(tmp_path / "missing.yaml")


# ----------------------------------------------------------------------------- admits


def test_admits_refuses_what_is_clearly_outside_and_says_which_extent():
    surface = oc.class_for_skill("surface_grasp")
    thin = surface.admits(estimate(0.10, 0.012, 0.01))  # a 12 mm bar: narrower than a finger
    assert not thin and "width" in thin.reason and "22 mm" in thin.reason
    assert "§6.3.1" in thin.reason
    tall = surface.admits(estimate(0.08, 0.05, 0.20))
    assert not tall and "height 200 mm > 110 mm" in tall.reason
    pinch = oc.class_for_skill("pinch_grasp")
    wide = pinch.admits(estimate(0.1145, 0.0335, 0.029))  # the wrench is no pinch object
    assert not wide and "width" in wide.reason and "length" in wide.reason


def test_admits_gives_perception_the_benefit_of_the_doubt():
    surface = oc.class_for_skill("surface_grasp")
    # a 21 mm-wide box (5 % under the 22 mm limit) is within the segmentation tolerance
    assert surface.admits(estimate(0.10, 0.021, 0.02))
    # a triangle's ellipse axis is 0.82 x its side: a 22 mm triangle perceived as 18 mm
    assert surface.admits(estimate(0.10, 0.022, 0.02, factor=0.82))
    # unknown height (no depth image) is not judged
    assert surface.admits(estimate(0.10, 0.04, math.nan))
    # a blob cut off by the image border only bounds its size from below: not "too small" ...
    assert surface.admits(estimate(0.10, 0.005, 0.02, touches_border=True))
    # ... but still "too large"
    assert not surface.admits(estimate(0.40, 0.05, 0.02, touches_border=True))


def test_sdm_class_checks_the_extent_across_the_palm_at_the_object_yaw():
    sdm = oc.class_for_skill("reactive_align_grasp")
    block = (0.089, 0.038, 0.15)
    assert sdm.admits(estimate(*block, yaw=0.0))  # 89 mm across the 100 mm grasper
    assert sdm.admits(estimate(*block, yaw=math.pi / 2))  # 38 mm across, 89 mm deep
    wide = sdm.admits(estimate(0.119, 0.11, 0.15, yaw=math.pi / 4))
    assert not wide and "across the palm" in wide.reason


def test_sdm_class_takes_spheres_only_from_the_distal_reach(tmp_path):
    """The SDM close envelops a sphere only if the distals reach it at the zero position
    (shape_min_m.sphere, grasp_nodes.experiments.sdm_reach): below, the class refuses the
    true geometry with the reason and the sampler never draws one; a cylinder of the same
    size stays inside (its full section is reached); a perceived round blob carries no shape,
    so perception is not refused on it."""
    from grasp_nodes.experiments.object_sampler import sample_objects

    sdm = oc.class_for_skill("feed_forward_grasp")
    bound = sdm.shape_min["sphere"].lo
    assert 0.085 < bound < 0.092 and "distal" in sdm.shape_min["sphere"].source
    d = 0.084  # the session-11 seed-11 sphere that dropped out at 84 mm
    small = sdm.contains(d, d, d, 0.39, 0.31, across=d, shape="sphere")
    assert not small and "sphere" in small.reason and "distal" in small.reason
    assert sdm.contains(d, d, 0.15, 0.15, 0.31, across=d, shape="cylinder")
    assert sdm.contains(0.09, 0.09, 0.09, 0.2, 0.5, across=0.09, shape="sphere")
    assert sdm.admits(estimate(d, d, d, factor=1.0))
    assert "sphere width >= 88.4 mm" in sdm.describe()
    cat = oc.load_object_classes()
    spheres = [o for seed in (1, 2, 3) for o in sample_objects(
        sdm, cat.density_kg_m3, 20, seed, tmp_path) if o.kind == "sphere"]
    assert spheres and min(o.width_m for o in spheres) >= bound


G = 9.81


def test_the_sdm_payload_is_friction_limited_by_the_measured_squeeze():
    """m_max(mu) = min(0.5 kg, mu F_grip / g), F_grip the lowest summed contact normal force
    measured on the probe objects (docs/generality/sdm_payload/grip_force.txt); the
    session-12 seed-11/13 losses lie above it, the template objects below; perception has no
    mass, so an estimate is not refused on it."""
    catalog = oc.load_object_classes()
    sdm = catalog.classes["sdm_grasper"]
    grip = catalog.payloads[("sdm", "power")].friction_grip_n
    measured = CONFIG.parent / "docs" / "generality" / "sdm_payload" / "grip_force.txt"
    lowest = [float(line.split()[1]) for line in measured.read_text().splitlines()
              if line.startswith("lowest:")]
    assert grip == pytest.approx(min(lowest), abs=0.05)
    for mu in (0.3, 0.34, 0.5, 0.79, 0.9):
        assert sdm.mass_for(mu).hi == pytest.approx(min(0.5, mu * grip / G))
        assert sdm.mass_for(mu).lo == sdm.mass.lo == 0.01
    assert sdm.mass_for(0.3).hi == pytest.approx(0.19, abs=0.005)
    assert sdm.mass_for(0.9).hi == sdm.mass.hi == 0.5
    for d, mass, mu in ((0.091, 0.401, 0.31), (0.096, 0.438, 0.34), (0.093, 0.424, 0.34)):
        lost = sdm.contains(d, d, d, mass, mu, across=d, shape="sphere")
        assert not lost and "friction limit at mu" in lost.reason
        assert sdm.admits(estimate(d, d, d, factor=1.0))  # no mass in an estimate
    assert sdm.contains(0.09, 0.09, 0.09, 0.9 * 0.5, 0.9, across=0.09, shape="sphere")
    assert f"mu x {grip / G:.2f} kg" in sdm.describe()


def test_the_ihy_payloads_do_not_depend_on_friction():
    catalog = oc.load_object_classes()
    for cls in catalog.classes.values():
        if cls.hand == "ihy":
            assert catalog.payloads[(cls.hand, cls.grasp)].friction_grip_n is None
            assert all(cls.mass_for(mu) == cls.mass for mu in (0.0, 0.3, 0.9))
            assert "mu x" not in cls.describe()


@pytest.mark.parametrize("grip, needle", [
    (-1.0, "friction_grip_n: must be > 0"), (0, "friction_grip_n: must be > 0"),
    ("8 N", "friction_grip_n: expected a finite number"),
    (True, "friction_grip_n: expected a finite number"),
    (float("nan"), "friction_grip_n: expected a finite number"),
    (0.001, "below mass_min_kg"),  # at mu 0.3: 0.03 g, lighter than the lightest object
])
def test_a_bad_friction_grip_is_a_config_error(grip, needle):
    d = copy.deepcopy(doc())
    d["hands"]["sdm"]["payload_kg"]["power"]["friction_grip_n"] = grip
    with pytest.raises(ConfigError) as err:
        oc.parse_object_classes(d)
    assert needle in str(err.value) and "hands.sdm.payload_kg.power" in str(err.value)


def test_a_shape_minimum_must_name_a_shape_of_the_class():
    bad = doc()
    bad["classes"]["surface"]["shape_min_m"] = {"sphere": {"value": 0.05, "source": "x"}}
    with pytest.raises(ConfigError, match=r"shape_min_m\.sphere"):
        oc.parse_object_classes(bad)


# ----------------------------------------------------------------------------- the hook

@pytest.fixture(scope="module")
def ihy() -> HandInfo:
    from sim_bridge.world import create_hand  # the real hand's description, no world needed

    return create_hand("ihy").info()


class NoTickPort:
    """A port a refused skill must never drive."""

    control_period = 0.01

    def __init__(self, hand: HandInfo) -> None:
        self.hand = hand

    def now(self) -> float:
        return 1.5

    def read(self) -> SensorBatch:
        raise AssertionError("a refused skill read the sensors")

    send = advance = read


def test_a_clearly_outside_estimate_ends_the_skill_refused_not_with_an_error(ihy):
    skill = make_skill("pinch_grasp")
    result = run_skill(skill, NoTickPort(ihy), detector=None,
                       request=SkillRequest(estimate=estimate(0.1145, 0.0335, 0.029)))
    assert result.outcome == "refused" and not result.success
    assert "narrower than a finger" in result.reason and "width" in result.reason
    assert result.state_trace[-1][1] == "refused" and result.duration_s == 0.0
    assert skill.done and skill.safe_cmd(3).arm.mode == "stop"


def test_an_estimate_inside_the_class_starts_the_skill(ihy):
    skill = make_skill("pinch_grasp")
    skill.start(SkillRequest(estimate=estimate(0.016, 0.016, 0.03, factor=1.0)), ihy, 0.0)
    assert not skill.done and skill.state not in ("idle", "refused")
    assert np.all(np.isfinite(skill.target))


def test_a_target_request_without_an_estimate_is_never_refused(ihy):
    skill = make_skill("surface_grasp")
    skill.start(SkillRequest(target=(0.0, 0.0, 0.2, 0.0)), ihy, 0.0)
    assert not skill.done


def test_bad_requests_still_raise_before_any_class_check(ihy):
    from grasp_nodes.core.errors import SkillError

    skill = make_skill("pinch_grasp")
    with pytest.raises(SkillError, match="no parameter"):
        skill.start(SkillRequest(estimate=estimate(0.2, 0.2), params={"bogus": 1}), ihy, 0.0)
    assert skill.state == "idle" and not skill.done


def test_grasp_skills_shows_each_class(capsys):
    from grasp_nodes.cli.main import main

    assert main(["skills"]) == 0
    out = capsys.readouterr().out
    assert "class: objects lying on a surface, wider than a finger" in out
    assert "class: (none declared: nothing refused)" in out  # exploration_stroke
    assert main(["skills", "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    assert rows["pinch_grasp"]["object_class"]["name"] == "pinch"
    assert rows["exploration_stroke"]["object_class"] is None
