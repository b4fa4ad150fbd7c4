"""The description of a node graph: which nodes to start, how, and when they count as up.

A graph file (`config/graph.yaml`) has this shape; every key except `nodes` and a node's
`name`/`entry` is optional, and any other key is a ConfigError:

    domain_id: 42             # int 0..232, or null: $ROS_DOMAIN_ID if set, else a free one
    arguments:                # launch arguments (grasp_nodes/launch/arguments.py): `name:=value`
      hand: {default: ihy, choices: [sdm, ihy], type: string, description: the hand}
    env: {NAME: value}        # extra environment for every node process
    nodes:
      - name: contact_detector                    # ROS node name (remaps __node)
        entry: grasp_nodes.nodes.contact_detector_node:main
        namespace: ""                             # "", "/a/b" or $(var x) (remaps __ns)
        parameters:                               # param files (relative to this file) and/or
          - contact_detector.yaml                 # inline dicts; applied in order, later wins
          - {piezo_threshold_v: 0.2, hand: $(var hand)}   # $(var x): argument x's value
        remaps: {from: to}                        # ROS name remaps
        required: true                            # its exit stops the whole graph
        respawn: false                            # restart it when it exits (process mode)
        respawn_delay: 1.0                        # s
        wait_for: {topics: [/contacts], services: []}   # readiness: visible in the ROS graph
          # advancing: [sim/tick]   # and a SimTick topic whose tick moves under the probe's
          #                         # eyes: every leg of the lockstep loop has delivered

Entry convention: `module:Class` names a composable node class (an rclpy `Node` subclass whose
`__init__(**kwargs)` forwards the keyword arguments to `Node.__init__`); `module:function` names
a console-script style `main()` that reads `sys.argv` (ROS arguments included) and spins until
shutdown. Composed mode needs a class: either `module:Class`, or a `main` carrying the class as
`main.node_class` (see `grasp_nodes.nodes.runtime.node_main`), or a module-level
`NODE_CLASS`. An entry without a colon is an executable (a path or a name on PATH).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.ros_names import normalise_namespace
from grasp_nodes.launch.arguments import (
    LaunchArgument,
    arguments_from_dict,
    parameter_values,
    resolve_values,
    substitute,
    substitute_text,
)

MAX_DOMAIN_ID = 232  # Fast DDS: highest domain whose RTPS ports fit below 65535

_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_MODULE_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")
_GRAPH_KEYS = {"arguments", "domain_id", "env", "nodes"}
_NODE_KEYS = {
    "name", "entry", "namespace", "parameters", "remaps", "required", "respawn",
    "respawn_delay", "wait_for",
}
_WAIT_KEYS = {"topics", "services", "advancing"}


@dataclass(frozen=True)
class NodeSpec:
    """One node of a graph (see the module docstring for the meaning of each field)."""

    name: str
    entry: str
    namespace: str = ""
    parameters: dict[str, Any] = field(default_factory=dict)  # inline, applied after the files
    param_files: tuple[Path, ...] = ()
    remaps: dict[str, str] = field(default_factory=dict)
    required: bool = True
    respawn: bool = False
    respawn_delay: float = 1.0
    wait_topics: tuple[str, ...] = ()
    wait_services: tuple[str, ...] = ()
    # SimTick topics that must advance (two ticks of one epoch seen by the readiness probe):
    # a visible topic proves nothing about delivery, a tick that moves proves the whole loop
    wait_advancing: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        _check_node_name(self.name, "node name")
        _check_entry(self.entry, self.name)
        object.__setattr__(self, "namespace", _normalise_namespace(self.namespace, self.name))
        if not isinstance(self.required, bool) or not isinstance(self.respawn, bool):
            raise ConfigError(f"node {self.name!r}: required/respawn must be true or false")
        delay = self.respawn_delay
        if isinstance(delay, bool) or not isinstance(delay, int | float) or not (
            math.isfinite(delay) and delay >= 0
        ):
            raise ConfigError(f"node {self.name!r}: respawn_delay must be a number >= 0 s")
        for src, dst in self.remaps.items():
            for part in (src, dst):
                _check_ros_name(part, f"node {self.name!r}: remap {src!r} -> {dst!r}")
        for topic in self.wait_topics:
            _check_ros_name(topic, f"node {self.name!r}: wait_for topic")
        for service in self.wait_services:
            _check_ros_name(service, f"node {self.name!r}: wait_for service")
        for topic in self.wait_advancing:
            _check_ros_name(topic, f"node {self.name!r}: wait_for advancing topic")
        _check_parameters(self.parameters, f"node {self.name!r}: parameters")

    @property
    def fqn(self) -> str:
        """Fully qualified node name, e.g. '/robot/contact_detector'."""
        return f"{self.namespace.rstrip('/')}/{self.name}" if self.namespace else f"/{self.name}"

    def resolve(self, name: str) -> str:
        """A topic/service name as this node sees it (relative names join its namespace)."""
        if name.startswith("/"):
            return name
        if name.startswith("~"):
            return self.fqn + name[1:]
        base = self.namespace.rstrip("/") if self.namespace else ""
        return f"{base}/{name}"

    @property
    def is_executable(self) -> bool:
        return ":" not in self.entry

    def to_dict(self) -> dict[str, Any]:
        """The YAML form of this node (param files as absolute paths)."""
        params: list[Any] = [str(p) for p in self.param_files]
        if self.parameters:
            params.append(dict(self.parameters))
        return {
            "name": self.name,
            "entry": self.entry,
            "namespace": self.namespace,
            "parameters": params,
            "remaps": dict(self.remaps),
            "required": self.required,
            "respawn": self.respawn,
            "respawn_delay": self.respawn_delay,
            "wait_for": {"topics": list(self.wait_topics), "services": list(self.wait_services),
                         "advancing": list(self.wait_advancing)},
        }


@dataclass(frozen=True)
class GraphSpec:
    """A set of nodes started together, with the DDS domain and environment they share."""

    nodes: tuple[NodeSpec, ...]
    domain_id: int | None = None
    env: dict[str, str] = field(default_factory=dict)
    arguments: tuple[LaunchArgument, ...] = ()  # declared launch arguments
    # the values this graph was resolved with (informational: the nodes carry them already,
    # so a graph rebuilt from to_dict(), which resolves the defaults, is still equal)
    argument_values: dict[str, str] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "nodes", tuple(self.nodes))
        object.__setattr__(self, "arguments", tuple(self.arguments))
        if not self.nodes:
            raise ConfigError("graph has no nodes")
        seen: set[str] = set()
        for node in self.nodes:
            if not isinstance(node, NodeSpec):
                raise ConfigError(f"graph nodes must be NodeSpec, got {type(node).__name__}")
            if node.fqn in seen:
                raise ConfigError(f"node {node.fqn!r} appears twice in the graph")
            seen.add(node.fqn)
        d = self.domain_id
        if d is not None and (isinstance(d, bool) or not isinstance(d, int)
                              or not 0 <= d <= MAX_DOMAIN_ID):
            raise ConfigError(f"domain_id must be an integer 0..{MAX_DOMAIN_ID} or null, got {d!r}")
        for key, value in self.env.items():
            if not isinstance(key, str) or not key or not isinstance(value, str):
                raise ConfigError(f"env entries must be non-empty string -> string, got {key!r}")

    def node(self, name: str) -> NodeSpec:
        for node in self.nodes:
            if name in (node.name, node.fqn):
                return node
        raise ConfigError(f"graph has no node {name!r}")

    def to_dict(self) -> dict[str, Any]:
        """The YAML form: nodes as resolved, the argument declarations as declared."""
        return {
            "arguments": {a.name: a.to_dict() for a in self.arguments},
            "domain_id": self.domain_id,
            "env": dict(self.env),
            "nodes": [n.to_dict() for n in self.nodes],
        }


def load_graph(path: str | Path, *, check_files: bool = True,
               arguments: Mapping[str, str] | None = None) -> GraphSpec:
    """Read and strictly validate a graph YAML file (ConfigError on anything malformed);
    `arguments` (name -> value text) override the declared defaults (unknown -> ConfigError)."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"cannot read graph file {path}: {exc}") from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"graph file {path} is not valid YAML: {exc}") from exc
    try:
        return graph_from_dict(data, base_dir=path.parent, check_files=check_files,
                               arguments=arguments)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def graph_from_dict(
    data: Any, *, base_dir: str | Path = ".", check_files: bool = True,
    arguments: Mapping[str, str] | None = None,
) -> GraphSpec:
    """Build a GraphSpec from the YAML structure; relative param files join `base_dir`,
    `$(var name)` parameter values take the argument's value (given, else its default)."""
    if not isinstance(data, Mapping):
        raise ConfigError("graph must be a mapping with a 'nodes' list")
    _reject_unknown(data, _GRAPH_KEYS, "graph")
    nodes = data.get("nodes")
    if not isinstance(nodes, list) or not nodes:
        raise ConfigError("graph 'nodes' must be a non-empty list")
    env = data.get("env") or {}
    if not isinstance(env, Mapping):
        raise ConfigError("graph 'env' must be a mapping NAME: value")
    env = {str(k): _env_value(k, v) for k, v in env.items()}
    declared = arguments_from_dict(data.get("arguments"))
    values = resolve_values(declared, arguments)
    typed = parameter_values(declared, values)
    specs = tuple(
        _node_from_dict(item, i, Path(base_dir), check_files, values, typed)
        for i, item in enumerate(nodes)
    )
    return GraphSpec(nodes=specs, domain_id=data.get("domain_id"), env=env,
                     arguments=declared, argument_values=values)


def _node_from_dict(item: Any, index: int, base_dir: Path, check_files: bool,
                    values: Mapping[str, str], typed: Mapping[str, Any]) -> NodeSpec:
    where = f"nodes[{index}]"
    if not isinstance(item, Mapping):
        raise ConfigError(f"{where} must be a mapping, got {type(item).__name__}")
    if isinstance(item.get("name"), str):
        where = f"node {item['name']!r}"
    _reject_unknown(item, _NODE_KEYS, where)
    for key in ("name", "entry"):
        if not isinstance(item.get(key), str) or not item[key]:
            raise ConfigError(f"{where}: '{key}' is required and must be a non-empty string")
    namespace = item.get("namespace") or ""
    if not isinstance(namespace, str):
        raise ConfigError(f"{where}: namespace must be a string")
    namespace = substitute_text(namespace, values, f"{where}: namespace")
    inline, files = _parse_parameters(item.get("parameters"), where, base_dir, check_files)
    inline = substitute(inline, typed, f"{where}: parameters")
    remaps = item.get("remaps") or {}
    if not isinstance(remaps, Mapping) or not all(
        isinstance(k, str) and isinstance(v, str) for k, v in remaps.items()
    ):
        raise ConfigError(f"{where}: remaps must be a mapping of name -> name")
    topics, services, advancing = _parse_wait_for(item.get("wait_for"), where)
    return NodeSpec(
        name=item["name"],
        entry=item["entry"],
        namespace=namespace,
        parameters=inline,
        param_files=files,
        remaps=dict(remaps),
        required=item.get("required", True),
        respawn=item.get("respawn", False),
        respawn_delay=item.get("respawn_delay", 1.0),
        wait_topics=topics,
        wait_services=services,
        wait_advancing=advancing,
    )


def _parse_parameters(
    value: Any, where: str, base_dir: Path, check_files: bool
) -> tuple[dict[str, Any], tuple[Path, ...]]:
    if value is None:
        return {}, ()
    items = value if isinstance(value, list) else [value]
    inline: dict[str, Any] = {}
    files: list[Path] = []
    for item in items:
        if isinstance(item, Mapping):
            _check_parameters(item, f"{where}: parameters")
            inline.update(item)
        elif isinstance(item, str) and item:
            path = Path(item).expanduser()
            path = path if path.is_absolute() else (base_dir / path)
            if check_files and not path.is_file():
                raise ConfigError(f"{where}: parameter file {path} does not exist")
            files.append(path.resolve() if check_files else path)
        else:
            raise ConfigError(
                f"{where}: each parameters entry must be a file path or a mapping, got {item!r}"
            )
    return inline, tuple(files)


def _parse_wait_for(value: Any, where: str) -> tuple[tuple[str, ...], ...]:
    """(topics, services, advancing) of a node's wait_for."""
    if value is None:
        return (), (), ()
    if not isinstance(value, Mapping):
        raise ConfigError(f"{where}: wait_for must be a mapping with 'topics', 'services' "
                          "and/or 'advancing'")
    _reject_unknown(value, _WAIT_KEYS, f"{where}: wait_for")
    out = []
    for key in ("topics", "services", "advancing"):
        names = value.get(key) or []
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise ConfigError(f"{where}: wait_for.{key} must be a list of names")
        out.append(tuple(names))
    return tuple(out)


def _check_parameters(params: Any, where: str) -> None:
    if not isinstance(params, Mapping):
        raise ConfigError(f"{where} must be a mapping")
    for key, value in params.items():
        if not isinstance(key, str) or not key:
            raise ConfigError(f"{where}: parameter names must be non-empty strings, got {key!r}")
        if isinstance(value, Mapping):
            _check_parameters(value, f"{where}.{key}")
        elif isinstance(value, list):
            if not value or len({type(v) for v in value}) != 1 or not isinstance(
                value[0], bool | int | float | str
            ):
                raise ConfigError(
                    f"{where}: parameter {key!r} must be a non-empty list of one scalar type"
                )
        elif not isinstance(value, bool | int | float | str):
            raise ConfigError(f"{where}: parameter {key!r} has unsupported value {value!r}")


def _env_value(key: Any, value: Any) -> str:
    if isinstance(value, bool) or not isinstance(value, str | int | float):
        raise ConfigError(f"env {key!r} must be a string or number, got {value!r}")
    return str(value)


def _reject_unknown(data: Mapping, allowed: set[str], where: str) -> None:
    unknown = sorted(str(k) for k in data if k not in allowed)
    if unknown:
        raise ConfigError(
            f"{where}: unknown key(s) {', '.join(unknown)} (allowed: {', '.join(sorted(allowed))})"
        )


def _check_node_name(name: Any, what: str) -> None:
    if not isinstance(name, str) or not _NAME_RE.match(name):
        raise ConfigError(f"{what} {name!r} is not a valid ROS name ([A-Za-z_][A-Za-z0-9_]*)")


def _check_entry(entry: Any, node: str) -> None:
    if not isinstance(entry, str) or not entry.strip():
        raise ConfigError(f"node {node!r}: entry must be 'module:attr' or an executable")
    if ":" in entry:
        module, _, attr = entry.partition(":")
        if not _MODULE_RE.match(module) or not _NAME_RE.match(attr):
            raise ConfigError(
                f"node {node!r}: entry {entry!r} is not 'package.module:Class' or ':function'"
            )


def _normalise_namespace(namespace: Any, node: str) -> str:
    try:
        return normalise_namespace(namespace)
    except ConfigError as exc:
        raise ConfigError(f"node {node!r}: {exc}") from None


def _check_ros_name(name: Any, what: str) -> None:
    if not isinstance(name, str) or not name:
        raise ConfigError(f"{what}: {name!r} is not a valid ROS name")
    body = name[1:] if name[0] in "/~" else name
    body = body.lstrip("/") if name.startswith("~") else body
    if not body:
        raise ConfigError(f"{what}: {name!r} is not a valid ROS name")
    for token in body.split("/"):
        if not _NAME_RE.match(token):
            raise ConfigError(f"{what}: {name!r} is not a valid ROS name")
