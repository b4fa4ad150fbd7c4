"""The one parameter validator (grasp_nodes.core.param_schema): types, ranges, names."""

import math

import numpy as np
import pytest

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.param_schema import ParamSchema, ParamSpec, flatten_ros_params

SCHEMA = ParamSchema("demo", (
    ParamSpec("rate_hz", 2.0, "publish rate", lo=0.1, hi=50.0),
    ParamSpec("gain", 1.0, "a gain", lo=0.0, lo_open=True, hi=math.inf),
    ParamSpec("ratio", 0.5, "a ratio", lo=0.0, hi=1.0, lo_open=True),
    ParamSpec("depth", 100, "queue depth", lo=1, hi=10000),
    ParamSpec("enabled", True, "on/off"),
    ParamSpec("mode", "lockstep", "pacing", choices=("lockstep", "realtime")),
    ParamSpec("frame", "world", "frame id", read_only=True),
    ParamSpec("size", [160, 120], "[w, h] px", lo=16, hi=1920, length=(2,)),
    ParamSpec("pose", [0.0, 0.0, 0.0], "[x, y, yaw]", length=(3,)),
    ParamSpec("dirs", ["runs/meshes"], "directories"),
))


@pytest.mark.parametrize("name, value, expected", [
    ("rate_hz", 0.1, 0.1), ("rate_hz", 50, 50.0), ("gain", 1e9, 1e9), ("ratio", 1.0, 1.0),
    ("depth", 1, 1), ("enabled", False, False), ("mode", "realtime", "realtime"),
    ("size", (640, 480), [640, 480]), ("pose", [1, 2.5, 0], [1.0, 2.5, 0.0]),
    ("dirs", ["a", "b"], ["a", "b"]),
    ("depth", np.int64(3), 3), ("enabled", np.bool_(True), True),  # numpy scalars
    ("rate_hz", np.float32(2.5), 2.5),
])
def test_accepts_and_types(name, value, expected):
    got = SCHEMA.validate(name, value)
    assert got == expected and type(got) is type(expected)


@pytest.mark.parametrize("name, value, words", [
    ("rate_hz", math.nan, "in [0.1, 50]"),
    ("rate_hz", math.inf, "finite"),
    ("rate_hz", -math.inf, "finite"),
    ("rate_hz", 50.0001, "in [0.1, 50]"),
    ("rate_hz", 0.0, "in [0.1, 50]"),
    ("rate_hz", "fast", "a float"),
    ("rate_hz", True, "a float"),  # a bool is not a number here
    ("rate_hz", 10 ** 400, "a float"),  # OverflowError inside float()
    ("gain", 0.0, "in (0, inf)"),  # open bound
    ("gain", math.inf, "finite"),
    ("ratio", 0.0, "in (0, 1]"),
    ("depth", 0, "in [1, 10000]"),
    ("depth", 2.0, "an int"),  # a float never for an int parameter
    ("depth", False, "an int"),
    ("enabled", 1, "a bool"),
    ("mode", "fast", "one of 'lockstep', 'realtime'"),
    ("mode", 3, "a str"),
    ("size", [160], "length 2"),
    ("size", [160, 8], "in [16, 1920]"),
    ("size", [160.0, 120.0], "a list of int"),
    ("size", "160x120", "a list of int"),
    ("pose", [0.0, math.nan, 0.0], "finite"),
    ("pose", [], "length 3"),
    ("dirs", [1], "a list of str"),
])
def test_refuses_with_name_and_what_is_allowed(name, value, words):
    with pytest.raises(ConfigError) as err:
        SCHEMA.validate(name, value)
    assert f"parameter {name!r}" in str(err.value) and words in str(err.value), str(err.value)


def test_unknown_name_lists_the_known():
    with pytest.raises(ConfigError, match=r"demo has no parameter 'rte_hz'; known: .*rate_hz"):
        SCHEMA.validate("rte_hz", 1.0)


def test_long_values_are_quoted_short():
    with pytest.raises(ConfigError) as err:
        SCHEMA.validate("mode", "x" * 10_000)
    assert len(str(err.value)) < 300 and "10002 characters" in str(err.value)


def test_a_rule_checks_the_typed_value():
    def not_in_0_1(v: float) -> None:
        if 0.0 < v <= 1.0:
            raise ConfigError("parameter 'r' must be 0 or > 1")
    spec = ParamSpec("r", 0.0, "ratio", lo=0.0, hi=math.inf, rule=not_in_0_1,
                     rule_text="0 or > 1")
    assert spec.check(2) == 2.0 and "0 or > 1" in spec.allowed()
    with pytest.raises(ConfigError, match="0 or > 1"):
        spec.check(0.5)


def test_table_errors_are_found_when_the_table_is_built():
    with pytest.raises(ConfigError, match=r"'x' must be a float, finite, in \[0, 1\], got 2\.0"):
        ParamSpec("x", 2.0, "out of its own range", lo=0.0, hi=1.0)
    with pytest.raises(ConfigError, match="type 'int'"):
        ParamSpec("x", 2.0, "wrong type", type="int")
    with pytest.raises(ConfigError, match="no parameter type"):
        ParamSpec("x", [], "empty list: rclpy cannot infer its type")
    with pytest.raises(ConfigError, match="declared twice"):
        ParamSchema("n", (ParamSpec("a", 1, ""), ParamSpec("a", 2, "")))


def test_descriptor_facts():
    assert SCHEMA["rate_hz"].closed_range() == (0.1, 50.0)
    assert SCHEMA["gain"].closed_range() is None  # infinite: no ROS range, checked here only
    assert SCHEMA["size"].type == "int_array" and SCHEMA["pose"].type == "float_array"
    assert SCHEMA.defaults()["size"] == [160, 120]
    assert ParamSpec("a", 1.0, "what", source="§4.3.4").descriptor_text() == "what [§4.3.4]"


def test_yaml_problems():
    good = {"demo": {"ros__parameters": {"rate_hz": 2.0, "mode": "lockstep",
                                         "size": [160, 120]}}}
    assert SCHEMA.yaml_problems(good) == []
    bad = {"demo": {"ros__parameters": {"rate_hz": 3, "nope": 1, "depth": 0}}}
    problems = SCHEMA.yaml_problems(bad)
    assert len(problems) == 3, problems
    assert any("rate_hz: the file says 3" in p for p in problems)
    assert any("no parameter 'nope'" in p for p in problems)
    assert any("'depth' must be" in p for p in problems)
    assert SCHEMA.yaml_problems({"other": {"ros__parameters": {}}})
    assert flatten_ros_params({"n": {"ros__parameters": {"a": {"b": 1}, "c": 2}}}, "n") == \
        {"a.b": 1, "c": 2}
