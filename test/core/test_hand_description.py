"""Hand descriptions as data (config/hands/<hand>.yaml -> HandInfo), without the simulator."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from grasp_nodes.core import hand_description as hd
from grasp_nodes.core.errors import ConfigError, SpecError

ROOT = Path(__file__).resolve().parents[2]


def _write(tmp_path: Path, hand: str, edit) -> Path:
    """A copy of a shipped description with ``edit(data)`` applied."""
    data = yaml.safe_load((hd.HANDS_DIR / f"{hand}.yaml").read_text())
    edit(data)
    path = tmp_path / f"{hand}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.unit
def test_every_shipped_hand_loads_with_its_variants():
    assert hd.known_hands() == ("ihy", "sdm", "test_finger")
    for base in hd.known_hands():
        soft, stiff = hd.hand_info(base), hd.hand_info(base + "_stiff")
        assert (soft.name, stiff.name, soft.stiff, stiff.stiff) == (base, base + "_stiff",
                                                                     False, True)
        assert [lk.name for lk in soft.links] == [lk.name for lk in stiff.links]  # same bodies
        assert soft.params["palm_normal"] in ("horizontal", "down")
        for lk in soft.links:
            assert len(lk.taxels) == len(lk.taxel_positions_m)
            assert all(0.0 <= x <= lk.length_m for x in lk.taxel_positions_m)


@pytest.mark.unit
def test_what_the_nodes_read_from_the_descriptions():
    sdm = hd.hand_info("sdm")
    assert [lk.piezo_pad for lk in sdm.links if lk.piezo_pad] == [
        f"{f}_{s}" for f in ("f0", "f1", "f2", "f3") for s in ("proximal", "distal")]
    assert sdm.actuators == ("tendon",) and sdm.actuator_mode == "tension"
    assert sdm.params["finger_sides"] == {"f0": -1, "f1": -1, "f2": 1, "f3": 1}
    assert sdm.params["palm_width_m"] == pytest.approx(0.030, abs=5e-4)  # derived (§2.6)
    assert len(sdm.flexure_joints) == 8 and sdm.flexure_sensor_type == "phototransistor"
    assert hd.hand_info("sdm_stiff").flexure_joints == tuple(
        f"{f}_proximal_joint" for f in ("f0", "f1", "f2", "f3"))  # the locked joint has none
    ihy = hd.hand_info("ihy")
    assert ihy.encoder_joints == ("f0_proximal", "f1_proximal", "f2_proximal")
    assert ihy.link("f0_proximal").length_m == pytest.approx(0.065 + 0.012 / 2)
    assert len(ihy.link("palm").taxels) == 5 and ihy.flexure_sensor_type == "fibre"
    assert ihy.params["palm_normal"] == "down"
    assert hd.hand_info("ihy_stiff").flexure_joints == ()
    assert hd.hand_info("ihy", {"mounting": "side"}).params["palm_normal"] == "horizontal"
    tf = hd.hand_info("test_finger")
    assert tf.actuators == () and tf.encoder_joints == ("tf_joint",)
    assert hd.hand_info("test_finger_stiff").encoder_joints == ()


@pytest.mark.unit
def test_loading_needs_no_simulator():
    code = ("import sys; from grasp_nodes.core.hand_description import hand_info; "
            "[hand_info(h) for h in ('sdm', 'ihy_stiff', 'test_finger')]; "
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
            "('pybullet', 'sim_bridge', 'rclpy')); print(bad); sys.exit(bool(bad))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr


@pytest.mark.unit
def test_unknown_hand_and_missing_file_are_named():
    with pytest.raises(SpecError, match="unknown hand 'robotiq'"):
        hd.hand_info("robotiq")
    with pytest.raises(SpecError):
        hd.hand_info("")
    with pytest.raises(ConfigError, match=r"no_such\.yaml"):
        hd.load_hand_description("sdm", path=Path("/nonexistent/no_such.yaml"))


def _drop(section: str, key: str):
    return lambda d: d[section].pop(key)


def _set(section: str, key: str, value):
    return lambda d: d[section].__setitem__(key, value)


@pytest.mark.unit
@pytest.mark.parametrize(("hand", "edit", "match"), [
    ("sdm", _drop("mechanics", "distal_length_m"), "lacks .*distal_length_m"),
    ("sdm", _set("mechanics", "proximal_lenght_m", 0.07), "unknown key.*proximal_lenght_m"),
    ("sdm", _set("mechanics", "max_tension_n", math.nan), "max_tension_n must be finite"),
    ("sdm", _set("mechanics", "distal_length_m", -0.05), "distal_length_m must be >= 0"),
    ("sdm", _set("mechanics", "link_height_m", True), "link_height_m must be a number"),
    ("sdm", _set("mechanics", "grasper_width_m", 0.01), "grasper_width_m too small"),
    ("sdm", lambda d: d.__setitem__("finger_sides", {"f0": -1}), "finger_sides"),
    ("sdm", lambda d: d.__setitem__("model", "robotiq"), "model must be one of"),
    ("sdm", lambda d: d.__setitem__("colour", "red"), "unknown key.*colour"),
    ("sdm", lambda d: d["flexure_sensor"].__setitem__("type", "strain"), "flexure sensor type"),
    ("test_finger", lambda d: d.__setitem__("fingers", ["a", "b"]), "one finger"),
    ("test_finger", lambda d: d.pop("mechanics"), "mechanics missing"),
    ("ihy", _set("geometry", "flexure_length", 0.05), "flexure_length must be shorter"),
    ("ihy", _drop("springs", "k_prox"), "springs.k_prox must be a number"),
    ("ihy", _set("sensors", "taxels_palm", 2.5), "taxels_palm must be a whole number"),
    ("ihy", lambda d: d.__setitem__("mounting", "sideways"), "mounting must be one of"),
    ("ihy", lambda d: d.__setitem__("thumb", "f0"), "thumb opposite"),
    ("ihy", lambda d: d.__setitem__("arm_start", {"overhead": [0, 0, "up", 0]}), "arm_start"),
])
def test_a_malformed_description_names_the_key(tmp_path, hand, edit, match):
    path = _write(tmp_path, hand, edit)
    with pytest.raises(ConfigError, match=match):
        hd.load_hand_description(hand, path=path)


@pytest.mark.unit
def test_overrides_merge_key_by_key_and_are_checked():
    d = hd.load_hand_description("ihy", {"geometry": {"open_splay": 0.5}})
    assert d.data["geometry"]["open_splay"] == 0.5
    assert d.data["geometry"]["palm_width"] == 0.1  # the rest of the section kept
    assert d.info().params["open_splay_rad"] == 0.5
    assert hd.load_hand_description("sdm", {"arm": "ideal"}).default_arm == "ideal"
    with pytest.raises(ConfigError):
        hd.load_hand_description("ihy", {"mounting": "sideways"})
    with pytest.raises(ConfigError):
        hd.load_hand_description("sdm", ["not", "a", "mapping"])
    # the shipped file itself is never changed by an override
    assert hd.load_hand_description("ihy").data["geometry"]["open_splay"] == 0.6
