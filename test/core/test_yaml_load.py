"""core.yaml_load parses and emits with libyaml: what yaml.safe_load / safe_dump give (#17)."""

from pathlib import Path

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from grasp_nodes.core.yaml_load import safe_dump, safe_load

pytestmark = pytest.mark.unit
CONFIG = Path(__file__).resolve().parents[2] / "config"


def test_every_config_file_loads_the_same():
    files = sorted(CONFIG.rglob("*.yaml"))
    assert len(files) >= 5
    for path in files:
        text = path.read_text()
        assert safe_load(text) == yaml.safe_load(text), path


def test_yaml_1_1_scalars_and_errors_as_safe_load():
    text = "a: 1e-3\nb: 1.0e-3\nc: yes\nd: 0o17\ne: 017\nf: .inf\ng: ~\nh: 2026-12-17\n"
    assert safe_load(text) == yaml.safe_load(text)
    with pytest.raises(yaml.YAMLError):
        safe_load("a: [1, 2\n")
    with pytest.raises(yaml.YAMLError):  # no arbitrary objects: still a safe loader
        safe_load("!!python/object/apply:os.system ['true']")


def test_dump_writes_what_safe_dump_writes_for_bag_metadata(tmp_path):
    from grasp_nodes.bag.recorder import BagWriter, qos_yaml

    writer = BagWriter(tmp_path / "bag", metadata={"git": "abc+dirty", "note": "a: b # c"})
    writer.add_topic("/hand/joint_states", "sensor_msgs/msg/JointState")
    writer.write("/hand/joint_states", b"\x00\x01\x00\x00", 1_766_000_000_000_000_000)
    doc = writer.close()
    options = {"default_flow_style": False, "sort_keys": False}
    assert safe_dump(doc, **options) == yaml.safe_dump(doc, **options)
    assert (tmp_path / "bag" / "metadata.yaml").read_text() == yaml.safe_dump(doc, **options)
    qos = writer.topics["/hand/joint_states"].qos
    assert qos_yaml(qos) == yaml.safe_dump(qos, **options)


_SCALARS = st.one_of(st.none(), st.booleans(), st.integers(), st.text(max_size=40),
                     st.floats(allow_nan=False))
_DOCS = st.recursive(_SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=10), inner, max_size=4)),
    max_leaves=20)


@settings(max_examples=200, deadline=None)
@given(_DOCS)
def test_dump_round_trips_as_safe_dump_does(doc):
    assert safe_load(safe_dump(doc)) == yaml.safe_load(yaml.safe_dump(doc)) == doc


def test_dump_refuses_arbitrary_objects_as_safe_dump_does():
    with pytest.raises(yaml.representer.RepresenterError):
        safe_dump(object())
