"""config/<node>.yaml cannot drift from the node's parameter table (issue 12 part 4).

Every key of a node's parameter file is a parameter of that node's ParamSchema, its value
passes the schema's validator and equals the schema's default: the file documents the defaults
(with their reasons, in comments) and never carries a second set of them. The inline
parameters of config/graph.yaml (overrides by design, e.g. {hand: $(var hand)}) must be parameters
of the node they are given to and valid values of it, for every declared choice of the launch
arguments.
"""

from __future__ import annotations

import importlib

import pytest
import yaml

from grasp_nodes.core.config_files import CONFIG_DIR
from grasp_nodes.core.param_schema import ParamSchema
from grasp_nodes.launch import load_graph

# node name -> module holding its PARAMS table (the one source of its parameters)
SCHEMAS = {
    "contact_detector": "grasp_nodes.nodes.contact_detector_node",
    "contact_markers": "grasp_nodes.nodes.contact_markers_node",
    "sim_bridge": "sim_bridge.node",
    "skill_executor": "grasp_nodes.nodes.skill_executor_node",
    "space_sweeper": "grasp_nodes.nodes.space_sweeper_node",
}


# values a file gives on purpose instead of the default, and why
OVERRIDES = {
    "contact_detector": {"hand": "the default graph simulates the i-HY (sim_bridge.yaml); the "
                                 "node's own default (sdm) is kept as it was"},
}


def _schema(node: str) -> ParamSchema:
    schema = importlib.import_module(SCHEMAS[node]).PARAMS
    assert schema.node == node
    return schema


@pytest.mark.parametrize("node", sorted(SCHEMAS))
def test_config_file_is_the_schema(node):
    doc = yaml.safe_load((CONFIG_DIR / f"{node}.yaml").read_text())
    assert _schema(node).yaml_problems(doc, OVERRIDES.get(node, {})) == []


# rclpy's own parameters, declared by every node (not in a node's table)
RCLPY_PARAMETERS = {"use_sim_time"}


# namespaces YAML 1.1 would type as bools or null: names, so they must reach as strings
YAML_LOOKING_NAMESPACES = ("yes", "no", "on", "off", "true", "null")


def _every_argument_choice(graph) -> list[dict[str, str]]:
    """The defaults, then each declared choice of each argument ($(var x) values), then the
    YAML-looking namespaces."""
    out: list[dict[str, str]] = [{}]
    for arg in graph.arguments:
        out += [{arg.name: choice} for choice in arg.choices]
        if arg.type == "namespace":
            out += [{arg.name: ns} for ns in YAML_LOOKING_NAMESPACES]
    return out


def test_graph_overrides_are_valid_parameters():
    declared = load_graph(CONFIG_DIR / "graph.yaml")
    checked = 0
    for values in _every_argument_choice(declared):
        graph = load_graph(CONFIG_DIR / "graph.yaml", arguments=values)
        for node in graph.nodes:
            if node.name not in SCHEMAS:
                continue
            assert [p.name for p in node.param_files] == [f"{node.name}.yaml"]  # checked above
            inline = {k: v for k, v in node.parameters.items() if k not in RCLPY_PARAMETERS}
            _schema(node.name).validate_all(inline)  # ConfigError names the key and its range
            checked += 1
    assert checked >= 4
