"""Values a fuzzer sends that once escaped the typed errors: integers beyond float range and
kilobyte or deeply nested YAML in RunSkill.param_values are refused as SkillError."""

from __future__ import annotations

import pytest

from grasp_nodes.core.errors import SkillError
from grasp_nodes.core.skills import make_skill

pytestmark = pytest.mark.unit


def test_a_skill_parameter_beyond_float_range_is_refused():
    with pytest.raises(SkillError, match=r"must be a number.*\(401 characters\)"):
        make_skill("surface_grasp", {"lift_m": 10**400})


@pytest.mark.parametrize("text, needle", [
    ("1" + "0" * 400, "characters long"),
    ("[" * 2000 + "]" * 2000, "characters long"),
    ("9" * 5000, "characters long"),
    ("[1, 2", "not a YAML scalar"),
    ("!!python/object:os.system", "not a YAML scalar"),
])
def test_param_values_that_are_not_short_yaml_scalars_are_refused(text, needle):
    from grasp_nodes.nodes.skill_executor_node import _parse_overrides

    with pytest.raises(SkillError, match=needle):
        _parse_overrides(["lift_m"], [text])


def test_nested_yaml_within_the_length_limit_is_refused_by_the_parameter_check():
    from grasp_nodes.nodes.skill_executor_node import _parse_overrides

    overrides = _parse_overrides(["lift_m"], ["[" * 100 + "]" * 100])
    with pytest.raises(SkillError, match="must be a number"):
        make_skill("surface_grasp", overrides)
