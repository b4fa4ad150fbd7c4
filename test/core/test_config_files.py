"""config/ is found in the source tree, else in an installed package's share/ directory."""

from __future__ import annotations

import pytest

from grasp_nodes.core import config_files

pytestmark = pytest.mark.unit


def test_source_tree_config_wins():
    assert config_files.config_dir() == config_files.SOURCE_CONFIG_DIR
    assert (config_files.config_dir("hands") / "ihy.yaml").is_file()


def test_installed_share_dir_when_the_source_tree_has_none(tmp_path, monkeypatch):
    prefix = tmp_path / "install"
    hands = prefix / "share" / "grasp_nodes" / "config" / "hands"
    hands.mkdir(parents=True)
    monkeypatch.setattr(config_files, "SOURCE_CONFIG_DIR", tmp_path / "no_source" / "config")
    monkeypatch.setattr(config_files.sys, "prefix", str(tmp_path / "venv"))
    monkeypatch.setenv("AMENT_PREFIX_PATH", f"{tmp_path / 'other'}:{prefix}")
    assert config_files.config_dir("hands") == hands
    assert config_files.config_dir() == hands.parent


def test_missing_everywhere_names_the_source_path(tmp_path, monkeypatch):
    monkeypatch.setattr(config_files, "SOURCE_CONFIG_DIR", tmp_path / "config")
    monkeypatch.setattr(config_files.sys, "prefix", str(tmp_path / "venv"))
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    assert config_files.config_dir("hands") == tmp_path / "config" / "hands"
