"""The recorder writes only into a new directory it names: never into an existing bag or
file, never through a symlink (grasp_nodes.bag.recorder.check_output_path)."""

from __future__ import annotations

import os

import pytest

from grasp_nodes.bag.errors import BagError
from grasp_nodes.bag.recorder import BagWriter, check_output_path

pytestmark = pytest.mark.unit


def test_output_through_a_symlink_or_onto_existing_data_is_refused(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()  # empty: a plain empty directory would be accepted
    os.symlink(elsewhere, tmp_path / "link")
    (tmp_path / "file").write_text("x")
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "keep.txt").write_text("keep")
    for path, needle in ((tmp_path / "link", "symlink"), (tmp_path / "file", "already exists"),
                         (tmp_path / "full", "already exists"),
                         (tmp_path / "a\nb", "control character")):
        with pytest.raises(BagError, match=needle):
            BagWriter(path)
    assert list(elsewhere.iterdir()) == [] and not (tmp_path / "a\nb").exists()
    assert (tmp_path / "full" / "keep.txt").read_text() == "keep"


def test_a_new_or_empty_directory_is_accepted(tmp_path):
    check_output_path(tmp_path / "new" / "bag")
    (tmp_path / "empty").mkdir()
    check_output_path(tmp_path / "empty")
    with BagWriter(tmp_path / "new" / "bag", metadata={}) as writer:
        assert writer.path.is_dir()
