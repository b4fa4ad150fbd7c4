"""Hypothesis strategies for hostile ROS input: any message type built from its own field
definitions (rosidl SLOT_TYPES), with NaN/inf, extreme integers, huge and mismatched arrays,
odd strings; plus the string families the graph's services parse (object specs, file names,
YAML scalars)."""

from __future__ import annotations

import importlib
import math

from hypothesis import strategies as st
from rosidl_parser.definition import (
    AbstractGenericString,
    AbstractNestedType,
    Array,
    BasicType,
    BoundedSequence,
    NamespacedType,
)

HUGE = 200_000  # elements of a "huge" array: ~1.6 MB of float64, well past any real batch

INT_RANGES = {
    "int8": (-2**7, 2**7 - 1), "uint8": (0, 2**8 - 1), "int16": (-2**15, 2**15 - 1),
    "uint16": (0, 2**16 - 1), "int32": (-2**31, 2**31 - 1), "uint32": (0, 2**32 - 1),
    "int64": (-2**63, 2**63 - 1), "uint64": (0, 2**64 - 1), "octet": (0, 255),
    "char": (0, 255),
}

HOSTILE_FLOATS = [math.nan, math.inf, -math.inf, 0.0, -0.0, 1e308, -1e308, 5e-324, 1e9, -1e9,
                  1e-9, 1.0, -1.0]

ODD_TEXT = ["", " ", "\x00", "\n", "a" * 5000, "ünïcødé 🙂", "%s%s%n", "${HOME}", "'", '"',
            "\\", "/", "..", "none", "None", "null"]

# YAML scalars the skill executor parses from RunSkill.param_values
YAML_ODDITIES = ["", "~", "null", "yes", "no", "on", ".nan", ".inf", "-.inf", "0x1F", "0o17",
                 "1e999", "1.0e+999", "1" + "0" * 400, "9" * 5000, "[1, 2", "{a: b}",
                 "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[1]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]",
                 "[" * 2000 + "]" * 2000, "&a [*a]", "*undefined", "!!python/object:os.system",
                 "!!binary aGVsbG8=", "? a", "- - -", "--- !!set {a, b}", "%YAML 1.2\n---\n1",
                 "'unterminated", "a: b: c", "\t1", "1\n2", "2001-12-14t21:59:43.10-05:00"]

# file names the services resolve inside their configured directory
PATH_ODDITIES = ["", "/", "/etc/passwd", "/tmp/../etc/x", "../x.npz", "../../etc/passwd",
                 "sub/../../x.npz", "~/x.npz", "./", ".", "..", "a\x00b.npz", "a\nb.npz",
                 "x" * 300 + ".npz", "a/" * 600 + "x.npz", "escape/victim.npz",
                 "victim_link.npz", "notes.npz", "nodir/map.npz", "map.txt", "good.npz",
                 "fuzz.npz", "loop_a.npz", "cube.obj", "link.obj", "secret.obj"]

SPEC_NUMBERS = ["0", "-1", "1e9", "1e-9", "nan", "inf", "-inf", "0.03", "0.1", "1e308",
                "1" + "0" * 400, "0x10", "", "abc"]


def hostile_floats() -> st.SearchStrategy[float]:
    return st.one_of(st.sampled_from(HOSTILE_FLOATS),
                     st.floats(allow_nan=True, allow_infinity=True),
                     st.floats(-1.0, 1.0))


def hostile_ints(typename: str) -> st.SearchStrategy[int]:
    lo, hi = INT_RANGES[typename]
    return st.one_of(st.sampled_from(sorted({lo, hi, 0, 1, max(lo, -1)})), st.integers(lo, hi))


def hostile_text(max_size: int = 40) -> st.SearchStrategy[str]:
    return st.one_of(st.sampled_from(ODD_TEXT), st.text(max_size=max_size))


def _sizes(small: int = 6) -> st.SearchStrategy[int]:
    return st.one_of(st.integers(0, small), st.sampled_from([0, 1, 100, 10_000, HUGE]))


def _basic(typename: str) -> st.SearchStrategy:
    if typename in ("float", "double", "long double"):
        return hostile_floats()
    if typename == "boolean":
        return st.booleans()
    if typename in INT_RANGES:
        return hostile_ints(typename)
    raise NotImplementedError(typename)


def _class_of(ns: NamespacedType) -> type:
    return getattr(importlib.import_module(".".join(ns.namespaces)), ns.name)


def _element(slot, overrides: dict) -> st.SearchStrategy:
    if isinstance(slot, BasicType):
        return _basic(slot.typename)
    if isinstance(slot, AbstractGenericString):
        return hostile_text()
    if isinstance(slot, NamespacedType):
        return st.deferred(lambda: messages(_class_of(slot), overrides))
    raise NotImplementedError(type(slot).__name__)


def _field(slot, overrides: dict) -> st.SearchStrategy:
    if not isinstance(slot, AbstractNestedType):
        return _element(slot, overrides)
    value = slot.value_type
    elem = _element(value, overrides)
    if isinstance(slot, Array):  # fixed size: rosidl refuses any other length
        return st.lists(elem, min_size=slot.size, max_size=slot.size)
    max_size = slot.maximum_size if isinstance(slot, BoundedSequence) else None
    if isinstance(value, BasicType) and value.typename in ("uint8", "octet", "char"):
        sizes = _sizes() if max_size is None else st.integers(0, max_size)
        return sizes.map(lambda n: bytes(i % 251 for i in range(n)))
    if isinstance(value, NamespacedType):  # nested messages: few, they are slow to build
        sizes = st.integers(0, 4) if max_size is None else st.integers(0, min(4, max_size))
        return sizes.flatmap(lambda n: st.lists(elem, min_size=n, max_size=n))
    sizes = _sizes() if max_size is None else st.integers(0, max_size)
    # a huge array repeats one drawn element: drawing 200 000 values one by one is too slow
    return st.tuples(st.lists(elem, max_size=6), elem, sizes).map(
        lambda t: t[0] if t[2] <= len(t[0]) else [*t[0], *([t[1]] * (t[2] - len(t[0])))])


def messages(cls: type, overrides: dict | None = None) -> st.SearchStrategy:
    """Instances of a ROS message class with every field hostile (within its type's range).

    overrides: {field name: strategy} for fields of that name at any depth (e.g. "spec" gets
    object specs instead of random text)."""
    overrides = overrides or {}
    fields = dict(zip(cls.get_fields_and_field_types(), cls.SLOT_TYPES, strict=True))
    strategies = {name: overrides[name] if name in overrides else _field(slot, overrides)
                  for name, slot in fields.items()}

    def build(values: dict):
        msg = cls()
        for name, value in values.items():
            setattr(msg, name, value)
        return msg

    return st.fixed_dictionaries(strategies).map(build)


def object_specs(catalog_names: list[str]) -> st.SearchStrategy[str]:
    """Object spec strings: catalog names, primitives with hostile numbers, file-backed shapes
    with odd file names, and free text."""
    number = st.sampled_from(SPEC_NUMBERS)
    keys = st.sampled_from(["x", "y", "z", "r", "h", "mass", "mu", "px", "py", "pz", "yaw",
                            "scale", "path", "colour", ""])
    primitive = st.tuples(st.sampled_from(["box", "cylinder", "sphere", *catalog_names]),
                          st.lists(st.tuples(keys, number), max_size=5)).map(
        lambda t: t[0] + (":" + ",".join(f"{k}={v}" for k, v in t[1]) if t[1] else ""))
    files = st.tuples(st.sampled_from(["mesh", "compound"]), st.sampled_from(PATH_ODDITIES),
                      st.sampled_from(["", ",scale=0.04", ",scale=1e9", ",scale=-1",
                                       ",scale=nan"])).map(lambda t: f"{t[0]}:path={t[1]}{t[2]}")
    sized = st.sampled_from(["0.03", "0.05", "0.1", "0.0005", "0.6", "1e9", "1e-9", "-0.03",
                             "nan", "inf"])
    extras = st.lists(st.tuples(st.sampled_from(["mass", "mu", "px", "py", "pz", "yaw"]),
                                st.sampled_from(["0.2", "0.5", "0", "-1", "1e6", "1e-6", "2.5",
                                                 "0.8", "nan"])),
                      max_size=3, unique_by=lambda kv: kv[0])
    complete = st.tuples(st.sampled_from([("sphere", ("r",)), ("cylinder", ("r", "h")),
                                          ("box", ("x", "y", "z"))]),
                         st.lists(sized, min_size=3, max_size=3), extras).map(
        lambda t: f"{t[0][0]}:" + ",".join(
            [f"{k}={v}" for k, v in zip(t[0][1], t[1], strict=False)]
            + [f"{k}={v}" for k, v in t[2]]))
    return st.one_of(st.sampled_from(["none", "", *catalog_names, "sphere:r=1e9",
                                      "sphere:r=0.03,mass=1e6", "teapot"]),
                     complete, complete, primitive, files, hostile_text(200))
