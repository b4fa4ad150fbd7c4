"""Launch arguments: `name:=value` on the command line, declared once in the graph file.

A graph file may declare arguments and use them, as whole values, in its inline parameters
and a node's `namespace` with the launch_ros substitution syntax:

    arguments:
      hand: {default: ihy, choices: [sdm, ihy], type: string, description: the simulated hand}
    nodes:
      - name: sim_bridge
        parameters: [sim_bridge.yaml, {hand: $(var hand)}]

`grasp launch hand:=sdm` and `ros2 launch grasp_nodes grasp_graph.launch.py hand:=sdm` both
resolve the graph through `load_graph(path, arguments=...)`, so the two launchers cannot drift.
An argument's `type` says how its value reaches a parameter (launch_ros: ParameterValue's
value_type):
  auto (default): typed the way `--ros-args -p name:=value` types it (YAML 1.1: `true` and
      `yes` are bools, `3` an int, anything else the string): for flags and numbers;
  string: the text as typed, always a string: for names (`object:=on` is the object 'on');
  namespace: a string that must be a ROS namespace (core.ros_names.normalise_namespace), else
      the argument is refused; it also gives the nodes' frame_prefix (`namespace:=yes` is
      /yes with frames yes/..., not the bool true).
A node's `namespace` field takes the text as typed whatever the type. `LAUNCHER_ARGUMENTS`
belong to the launchers (what they start beside the graph), not to any graph file.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import yaml

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.ros_names import normalise_namespace

_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_VAR_RE = re.compile(r"^\$\(var ([A-Za-z_][A-Za-z0-9_]*)\)$")
_ARG_KEYS = {"default", "description", "choices", "type"}
ARGUMENT_TYPES = ("auto", "string", "namespace")  # how a value reaches a parameter (above)


@dataclass(frozen=True)
class LaunchArgument:
    """One declared argument (launch_ros DeclareLaunchArgument: name, default, choices; `type`:
    how its value reaches a parameter, ARGUMENT_TYPES)."""

    name: str
    default: str
    description: str = ""
    choices: tuple[str, ...] = ()
    type: str = "auto"

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not _NAME_RE.match(self.name):
            raise ConfigError(f"launch argument name {self.name!r} is not [A-Za-z_][A-Za-z0-9_]*")
        if self.type not in ARGUMENT_TYPES:
            raise ConfigError(f"launch argument {self.name}: type {self.type!r} is not one of "
                              f"{', '.join(ARGUMENT_TYPES)}")
        object.__setattr__(self, "choices", tuple(self.choices))
        self.check(self.default)

    def check(self, value: str) -> str:
        """`value` if allowed, else a ConfigError naming the argument and what it allows."""
        if not isinstance(value, str):
            raise ConfigError(f"launch argument {self.name}: value must be a string, "
                              f"got {value!r}")
        if self.choices and value not in self.choices:
            raise ConfigError(f"launch argument {self.name}:={value!r} is not one of "
                              f"{', '.join(self.choices)}")
        if self.type == "namespace":
            try:
                normalise_namespace(value)
            except ConfigError as exc:
                raise ConfigError(f"launch argument {self.name}:={value!r}: {exc}") from None
        return value

    def parameter_value(self, value: str) -> Any:
        """The checked text `value` as a parameter value of this argument's type."""
        return typed_value(value) if self.type == "auto" else value

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"default": self.default}
        if self.description:
            out["description"] = self.description
        if self.choices:
            out["choices"] = list(self.choices)
        if self.type != "auto":
            out["type"] = self.type
        return out


# Started beside the graph by either launcher, whatever the graph file (not graph parameters).
LAUNCHER_ARGUMENTS: tuple[LaunchArgument, ...] = (
    LaunchArgument("record", "", "record every topic to this new MCAP rosbag2 directory "
                   "('' = no recording)", type="string"),
    LaunchArgument("viz", "false", "also serve the graph to Foxglove (viz_bridge, "
                   "ws://127.0.0.1:8765)", choices=("true", "false")),
)


def scalar_text(value: Any) -> str:
    """A YAML scalar as the text a user types after `:=` (false -> 'false')."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return ""
    if isinstance(value, int | float | str):
        return str(value)
    raise ConfigError(f"a launch argument value must be a scalar, got {value!r}")


def arguments_from_dict(data: Any) -> tuple[LaunchArgument, ...]:
    """The graph file's `arguments:` mapping (name -> {default, description, choices})."""
    if data is None:
        return ()
    if not isinstance(data, Mapping):
        raise ConfigError("graph 'arguments' must be a mapping name: {default, description, "
                          "choices}")
    out = []
    for name, spec in data.items():
        if not isinstance(spec, Mapping):
            raise ConfigError(f"argument {name!r} must be a mapping with a 'default'")
        unknown = sorted(str(k) for k in spec if k not in _ARG_KEYS)
        if unknown:
            raise ConfigError(f"argument {name!r}: unknown key(s) {', '.join(unknown)} "
                              f"(allowed: {', '.join(sorted(_ARG_KEYS))})")
        if "default" not in spec:
            raise ConfigError(f"argument {name!r}: 'default' is required")
        choices = spec.get("choices") or []
        if not isinstance(choices, list):
            raise ConfigError(f"argument {name!r}: choices must be a list")
        description = spec.get("description") or ""
        if not isinstance(description, str):
            raise ConfigError(f"argument {name!r}: description must be a string")
        kind = spec.get("type", "auto")
        if not isinstance(kind, str):
            raise ConfigError(f"argument {name!r}: type must be one of "
                              f"{', '.join(ARGUMENT_TYPES)}")
        out.append(LaunchArgument(str(name), scalar_text(spec["default"]), description,
                                  tuple(scalar_text(c) for c in choices), kind))
    names = [a.name for a in out]
    clash = sorted({a.name for a in LAUNCHER_ARGUMENTS} & set(names))
    if clash:
        raise ConfigError(f"argument(s) {', '.join(clash)} belong to the launchers, not to a "
                          "graph file")
    return tuple(out)


def resolve_values(declared: Iterable[LaunchArgument],
                   given: Mapping[str, str] | None) -> dict[str, str]:
    """Every declared argument's value: given (checked) or its default; unknown -> error."""
    declared = tuple(declared)
    by_name = {a.name: a for a in declared}
    given = dict(given or {})
    unknown = sorted(set(given) - set(by_name))
    if unknown:
        allowed = ", ".join(sorted(by_name)) or "none"
        raise ConfigError(f"unknown launch argument(s) {', '.join(unknown)} "
                          f"(this graph takes: {allowed})")
    return {a.name: a.check(given.get(a.name, a.default)) for a in declared}


def parameter_values(declared: Iterable[LaunchArgument], values: Mapping[str, str]
                     ) -> dict[str, Any]:
    """Each argument's value (text, from resolve_values) as a parameter value of its type."""
    return {a.name: a.parameter_value(values[a.name]) for a in declared if a.name in values}


def typed_value(text: str) -> Any:
    """A `:=` value typed as `--ros-args -p` types it (YAML scalar; '' stays a string)."""
    try:
        value = yaml.safe_load(text) if text else text
    except yaml.YAMLError:
        return text
    return value if isinstance(value, bool | int | float | str) else text


def substitute(params: Mapping[str, Any], values: Mapping[str, Any], where: str
               ) -> dict[str, Any]:
    """`params` with every whole-value `$(var name)` replaced by values[name], the argument's
    parameter value (parameter_values: typed by the argument's type)."""
    out: dict[str, Any] = {}
    for key, value in params.items():
        if isinstance(value, Mapping):
            out[key] = substitute(value, values, f"{where}.{key}")
        elif isinstance(value, list):
            out[key] = [_substitute_one(v, values, f"{where}.{key}") for v in value]
        else:
            out[key] = _substitute_one(value, values, f"{where}.{key}")
    return out


def substitute_text(value: str, values: Mapping[str, str], where: str) -> str:
    """A text field (a node's namespace) with a whole-value `$(var name)` replaced by the
    argument's text as given (not YAML-typed: a namespace is a name, never a number)."""
    if "$(" not in value:
        return value
    match = _VAR_RE.match(value.strip())
    if match is None:
        raise ConfigError(f"{where}: {value!r}: only a whole value '$(var NAME)' is substituted")
    if match.group(1) not in values:
        raise ConfigError(f"{where}: {value!r} names an undeclared argument "
                          f"{match.group(1)!r} (declare it under 'arguments')")
    return values[match.group(1)]


def _substitute_one(value: Any, values: Mapping[str, Any], where: str) -> Any:
    if not isinstance(value, str) or "$(" not in value:
        return value
    match = _VAR_RE.match(value.strip())
    if match is None:
        raise ConfigError(f"{where}: {value!r}: only a whole value '$(var NAME)' is substituted")
    name = match.group(1)
    if name not in values:
        raise ConfigError(f"{where}: {value!r} names an undeclared argument {name!r} "
                          "(declare it under 'arguments')")
    return values[name]


def parse_cli_arguments(tokens: Iterable[str]) -> dict[str, str]:
    """`["hand:=sdm", "object:=pvc_tube"]` -> {"hand": "sdm", ...}; malformed -> ConfigError."""
    out: dict[str, str] = {}
    for token in tokens:
        name, sep, value = token.partition(":=")
        if not sep or not _NAME_RE.match(name):
            raise ConfigError(f"launch argument {token!r} is not name:=value")
        if name in out:
            raise ConfigError(f"launch argument {name} given twice")
        out[name] = value
    return out
