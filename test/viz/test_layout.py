"""config/foxglove_layout.json (issue #15 part 3): the file is what grasp_nodes.viz.layout
builds with foxglove-sdk's layout classes, and every topic it names is one the graph
publishes (docs/design.md "Topics") or a plot topic the unroller makes for the hands' pads,
taxels and the F/T mount."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from grasp_nodes.core.hand_description import hand_info
from grasp_nodes.viz.layout import LAYOUT_FILE, layout_json

DESIGN = Path(__file__).resolve().parents[2] / "docs" / "design.md"


def _strings(node) -> list[str]:
    if isinstance(node, dict):
        return [s for k, v in node.items() for s in [k, *_strings(v)] if isinstance(s, str)]
    if isinstance(node, list):
        return [s for v in node for s in _strings(v)]
    return [node] if isinstance(node, str) else []


@pytest.mark.unit
def test_shipped_layout_is_the_built_one():
    assert LAYOUT_FILE.read_text() == layout_json(), "run python -m grasp_nodes.viz.layout"


@pytest.mark.unit
def test_layout_names_only_topics_that_exist():
    doc = json.loads(LAYOUT_FILE.read_text())
    panels = {p["panelType"] for p in _find(doc, "panelType")}
    assert {"ThreeDee", "Image", "Plot", "StateTransitions", "RawMessages"} <= panels
    design = set(re.findall(r"`(/[a-z_/]+)`", DESIGN.read_text()))
    design |= {"/camera/overhead/camera_info"}
    ihy, sdm = hand_info("ihy"), hand_info("sdm")
    plots = {f"/viz/hand/taxels/{lk.name}" for lk in ihy.links if lk.taxels}
    plots |= {f"/viz/hand/piezo/{lk.piezo_pad}" for lk in sdm.links if lk.piezo_pad}
    plots.add("/viz/mount/wrench")
    named = {re.split(r"[.{\[]", s)[0] for s in _strings(doc) if s.startswith("/")}
    assert named, doc
    assert named <= design | plots, sorted(named - design - plots)
    taxel_fields = {s.split(".", 1)[1] for s in _strings(doc) if s.startswith("/viz/hand/taxels/")}
    assert taxel_fields <= {t for lk in ihy.links for t in lk.taxels}


def _find(node, key):
    if isinstance(node, dict):
        if key in node:
            yield node
        for v in node.values():
            yield from _find(v, key)
    elif isinstance(node, list):
        for v in node:
            yield from _find(v, key)


@pytest.mark.unit
def test_a_namespaced_layout_names_the_same_topics_in_the_namespace_and_prefixed_frames():
    root, left = json.loads(layout_json()), json.loads(layout_json("left"))

    def names(doc) -> list[str]:
        return sorted(s for s in _strings(doc) if s.startswith("/"))

    moved = [s.replace("/viz/", "/viz/left/", 1) if s.startswith("/viz/") else "/left" + s
             for s in names(root)]
    assert names(left) == sorted(moved)
    (three_dee,) = [p for p in _find(left, "panelType") if p["panelType"] == "ThreeDee"]
    config = json.dumps(three_dee)
    assert '"followTf": "left/world"' in config and '"framePrefix": "left/"' in config
