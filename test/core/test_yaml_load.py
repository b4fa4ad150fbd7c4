"""core.yaml_load parses with libyaml and gives what yaml.safe_load gives (issue #17)."""

from pathlib import Path

import pytest
import yaml

from grasp_nodes.core.yaml_load import safe_load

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
