"""One declarative parameter table per node, and the one validator of its values (issue 12.4).

A node's parameters are a `ParamSchema`: a tuple of `ParamSpec` (name, default, type,
description, range or choices, read-only, and the source of the value where there is one), in
the style of generate_parameter_library's YAML, but as Python data so the ROS-free core, the
node and the tests read the same table. From it:

- the node declares its parameters with descriptors and ranges and validates every set
  (`grasp_nodes.nodes.param_declare`, the only rclpy code of the scheme);
- `config/<node>.yaml` is checked against it (`yaml_problems`; test/test_param_schema.py):
  every key is a parameter of that node, its value passes the validator, and it equals the
  default, so the file cannot drift from the code.

Types are those a ROS parameter can have: bool, int, float, str and lists of int, float, str.
The type is the default's, as rclpy infers it from the default at declaration (an int is
accepted for a float parameter, as YAML writes `1` for `1.0`; a float never for an int one).
Ranges are closed unless `lo_open` / `hi_open` say otherwise (ROS descriptor ranges are always
closed, so an open bound is enforced here only, and said in the descriptor's constraints text).
Every failure is a `ConfigError` naming the parameter and what it allows.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from grasp_nodes.core.errors import ConfigError

SCALAR_TYPES = ("bool", "int", "float", "str")
ARRAY_TYPES = ("int_array", "float_array", "str_array")
MAX_TEXT = 80  # characters of a bad value quoted in an error (a request may carry kilobytes)


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= MAX_TEXT else f"{text[:MAX_TEXT]}... ({len(text)} characters)"


def type_of(default: Any) -> str:
    """The ROS parameter type of a default value (as rclpy infers it at declaration)."""
    if isinstance(default, bool):
        return "bool"
    if isinstance(default, int):
        return "int"
    if isinstance(default, float):
        return "float"
    if isinstance(default, str):
        return "str"
    if isinstance(default, list | tuple) and default:
        kinds = {type_of(v) for v in default}
        if kinds == {"int"} or kinds == {"float"} or kinds == {"str"}:
            return f"{kinds.pop()}_array"
    raise ConfigError(f"no parameter type for default {_short(default)} (a non-empty list "
                      "of one type, or bool/int/float/str)")


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: its default, type, allowed values and why it has this default.

    `lo`/`hi` bound a number or every item of a number list; `choices` lists the allowed
    strings (or items); `length` the allowed list lengths; `rule` is a further check of the
    typed value (raise ConfigError; `rule_text` says it in words for the descriptor).
    """

    name: str
    default: Any
    description: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[Any, ...] = ()
    length: tuple[int, ...] = ()
    read_only: bool = False
    source: str = ""  # thesis section / measurement / assumption behind the default
    rule: Callable[[Any], None] | None = field(default=None, compare=False)
    rule_text: str = ""
    type: str = ""  # filled from the default

    def __post_init__(self) -> None:
        inferred = type_of(self.default)
        if self.type and self.type != inferred:
            raise ConfigError(f"parameter {self.name!r}: type {self.type!r} but its default "
                              f"{_short(self.default)} is {inferred!r}")
        object.__setattr__(self, "type", inferred)
        if isinstance(self.default, tuple):  # one form: rclpy and YAML give lists
            object.__setattr__(self, "default", list(self.default))
        self.check(self.default)  # a default outside its own range is a bug of the table

    # ---- what it allows ---------------------------------------------------------------
    @property
    def item_type(self) -> str:
        return self.type.removesuffix("_array")

    @property
    def is_array(self) -> bool:
        return self.type in ARRAY_TYPES

    def closed_range(self) -> tuple[float, float] | None:
        """(lo, hi) when both bounds are finite (the descriptor's range; ROS's is closed)."""
        if self.lo is None or self.hi is None or not (math.isfinite(self.lo)
                                                      and math.isfinite(self.hi)):
            return None
        return float(self.lo), float(self.hi)

    def allowed(self) -> str:
        """What the parameter allows, in words (error messages, descriptor constraints)."""
        parts = []
        if self.item_type == "float":
            parts.append("finite")
        if self.lo is not None or self.hi is not None:
            lo = "-inf" if self.lo is None else f"{self.lo:g}"
            hi = "inf" if self.hi is None or math.isinf(self.hi) else f"{self.hi:g}"
            lb = "(" if self.lo_open or self.lo is None else "["
            rb = ")" if self.hi_open or self.hi is None or math.isinf(self.hi) else "]"
            parts.append(f"in {lb}{lo}, {hi}{rb}")
        if self.choices:
            parts.append("one of " + ", ".join(repr(c) for c in self.choices))
        if self.length:
            parts.append("length " + " or ".join(str(n) for n in self.length))
        if self.rule_text:
            parts.append(self.rule_text)
        what = ", ".join(parts)
        article = "an" if self.item_type == "int" else "a"
        kind = f"a list of {self.item_type}" if self.is_array else f"{article} {self.item_type}"
        return f"{kind}{', ' + what if what else ''}"

    # ---- the validator ----------------------------------------------------------------
    def _refuse(self, value: Any, why: str = "") -> ConfigError:
        return ConfigError(f"parameter {self.name!r} must be {self.allowed()}, got "
                           f"{_short(value)}{' (' + why + ')' if why else ''}")

    def _item(self, value: Any, whole: Any) -> Any:
        kind = self.item_type
        is_bool = isinstance(value, bool | np.bool_)  # numpy scalars: values from arrays
        if kind == "bool":
            if not is_bool:
                raise self._refuse(whole)
            return bool(value)
        if kind == "str":
            if not isinstance(value, str):
                raise self._refuse(whole)
        elif is_bool or not isinstance(value, numbers.Real):  # a bool is not a number here
            raise self._refuse(whole)
        elif kind == "int":
            if not isinstance(value, numbers.Integral):
                raise self._refuse(whole)
            value = int(value)
        else:
            try:
                value = float(value)
            except OverflowError as exc:  # an int past 1e308
                raise self._refuse(whole) from exc
            if not math.isfinite(value):
                raise self._refuse(whole)
        if kind in ("int", "float"):
            if self.lo is not None and (value <= self.lo if self.lo_open else value < self.lo):
                raise self._refuse(whole)
            if self.hi is not None and (value >= self.hi if self.hi_open else value > self.hi):
                raise self._refuse(whole)
        if self.choices and value not in self.choices:
            raise self._refuse(whole)
        return value

    def check(self, value: Any) -> Any:
        """The typed value (list for arrays); ConfigError naming the parameter otherwise."""
        if self.is_array:
            if isinstance(value, str | bytes) or not isinstance(value, Iterable):
                raise self._refuse(value)
            items = list(value)
            if not items or (self.length and len(items) not in self.length):
                raise self._refuse(value)
            typed: Any = [self._item(v, value) for v in items]
        else:
            typed = self._item(value, value)
        if self.rule is not None:
            self.rule(typed)
        return typed

    def descriptor_text(self) -> str:
        """The description a ROS descriptor carries: what it is, and where the default is from."""
        return f"{self.description} [{self.source}]" if self.source else self.description


def flatten_ros_params(doc: Mapping, node: str) -> dict[str, Any]:
    """{"<node>": {"ros__parameters": {nested}}} (or a plain nested dict) -> dotted flat dict."""
    if node in doc:
        doc = doc[node]
        if not isinstance(doc, Mapping) or "ros__parameters" not in doc:
            raise ConfigError(f"{node}: expected a 'ros__parameters' mapping")
        doc = doc["ros__parameters"]
    if not isinstance(doc, Mapping):
        raise ConfigError(f"{node} parameters must be a mapping")
    out: dict[str, Any] = {}

    def walk(prefix: str, d: Mapping) -> None:
        for k, v in d.items():
            if isinstance(v, Mapping):
                walk(f"{prefix}{k}.", v)
            else:
                out[f"{prefix}{k}"] = v

    walk("", doc)
    return out


class ParamSchema:
    """The parameters of one node, by name (the single source of their defaults)."""

    def __init__(self, node: str, specs: Iterable[ParamSpec]) -> None:
        self.node = node
        self.specs: dict[str, ParamSpec] = {}
        for spec in specs:
            if spec.name in self.specs:
                raise ConfigError(f"{node}: parameter {spec.name!r} declared twice")
            self.specs[spec.name] = spec

    def __iter__(self):
        return iter(self.specs.values())

    def __contains__(self, name: object) -> bool:
        return name in self.specs

    def __getitem__(self, name: str) -> ParamSpec:
        try:
            return self.specs[name]
        except KeyError:
            raise ConfigError(f"{self.node} has no parameter {name!r}; known: "
                              f"{', '.join(sorted(self.specs))}") from None

    def names(self) -> tuple[str, ...]:
        return tuple(self.specs)

    def defaults(self) -> dict[str, Any]:
        return {s.name: s.default for s in self}

    def validate(self, name: str, value: Any) -> Any:
        """Typed value of parameter `name` (ConfigError: unknown name or value not allowed)."""
        return self[name].check(value)

    def validate_all(self, values: Mapping[str, Any]) -> dict[str, Any]:
        """Typed values of a mapping of parameters; the first bad one raises ConfigError."""
        return {name: self.validate(name, value) for name, value in values.items()}

    def yaml_problems(self, doc: Mapping, overrides: Iterable[str] = ()) -> list[str]:
        """What is wrong with a ROS parameters file of this node (empty list: nothing).

        `doc` is the parsed file; its sections for this node are `<node>:`, `/**/<node>:`
        (any namespace) and `/**:`, each `{ros__parameters: {...}}`, nested keys dotted.
        Every key must be a parameter of this schema, its value must pass the validator and
        equal the default (the file documents the defaults; it does not carry a second set of
        them), except the names in `overrides` (deliberate, said where they are listed).
        """
        sections = [k for k in doc if k in (self.node, "/**") or str(k).endswith("/" + self.node)]
        if not sections:
            return [f"no '{self.node}: ros__parameters:' section"]
        problems = []
        for section in sections:
            try:
                flat = flatten_ros_params({section: doc[section]}, section)
            except ConfigError as exc:
                problems.append(str(exc))
                continue
            for name, value in flat.items():
                try:
                    typed = self.validate(name, value)
                except ConfigError as exc:
                    problems.append(f"{section}: {exc}")
                    continue
                if typed != self[name].default and name not in overrides:
                    problems.append(f"{section}: {name}: the file says {_short(value)}, the "
                                    f"schema's default is {_short(self[name].default)}")
        return problems
