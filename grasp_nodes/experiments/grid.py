"""Offset grids for basin-of-attraction sweeps (thesis §2.4: a 10 mm grid of hand offsets).

CLI ranges are ``A:B:STEP`` (inclusive of B when B - A is a whole number of steps) or a
single value ``A``. Units as given on the command line: x and y in **millimetres** (the thesis
reports every basin in mm, §2.5/§5.4.3/§6.3.1), yaw in **degrees** (§5.4.2 "30 degrees
increments"). A suffix may make the unit explicit: ``mm`` / ``m`` for x, y and ``deg`` /
``rad`` for yaw, e.g. ``-0.1:0.1:0.01m``. Internally everything is SI: metres and radians.

Grid order: x fastest, then y, then yaw; ``Grid.points()[i]`` is grid index ``i``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.text_numbers import finite_number

MAX_POINTS_PER_AXIS = 10_000
MAX_GRID_POINTS = 200_000
_LENGTH_UNITS = {"mm": 1e-3, "m": 1.0}
_ANGLE_UNITS = {"deg": math.pi / 180.0, "rad": 1.0}


class GridError(ConfigError):
    """A sweep range (A:B:STEP) is empty, inverted, has a zero/negative step or is not a number."""


@dataclass(frozen=True)
class Axis:
    """One swept offset axis in SI units; `step` is the spacing (0 if given as one value)."""

    name: str  # "x" | "y" | "yaw"
    values: tuple[float, ...]
    step: float
    unit: str  # "m" | "rad"

    @property
    def size(self) -> int:
        return len(self.values)

    def as_array(self) -> np.ndarray:
        return np.asarray(self.values, dtype=float)

    def to_dict(self) -> dict:
        return {"name": self.name, "values": list(self.values), "step": self.step,
                "unit": self.unit}

    @classmethod
    def from_dict(cls, d: dict) -> Axis:
        return cls(d["name"], tuple(float(v) for v in d["values"]), float(d["step"]), d["unit"])


def _split_unit(text: str, units: dict[str, float], default: str) -> tuple[str, float]:
    for suffix in sorted(units, key=len, reverse=True):
        if text.endswith(suffix):
            return text[: -len(suffix)], units[suffix]
    return text, units[default]


def _number(token: str, what: str, text: str) -> float:
    return finite_number(token, f"{what} range {text!r}", GridError)


def parse_range(text: str, name: str) -> Axis:
    """Parse ``A:B:STEP`` or ``A`` for axis `name` ("x", "y" in mm; "yaw" in degrees)."""
    if name not in ("x", "y", "yaw"):
        raise GridError(f"unknown grid axis {name!r} (x, y, yaw)")
    units, default, si = ((_ANGLE_UNITS, "deg", "rad") if name == "yaw"
                          else (_LENGTH_UNITS, "mm", "m"))
    raw = (text or "").strip()
    if not raw:
        raise GridError(f"{name} range is empty (expected A:B:STEP, e.g. -100:100:10)")
    body, scale = _split_unit(raw.replace(" ", ""), units, default)
    parts = body.split(":")
    if len(parts) == 1:
        value = _number(parts[0], name, raw) * scale
        return Axis(name, (value,), 0.0, si)
    if len(parts) != 3 or not all(re.fullmatch(r"\S+", p) for p in parts):
        raise GridError(f"{name} range {raw!r}: expected A:B:STEP or a single value")
    start, stop, step = (_number(p, name, raw) for p in parts)
    if step <= 0:
        raise GridError(f"{name} range {raw!r}: step must be > 0 (got {parts[2]})")
    if stop < start:
        raise GridError(f"{name} range {raw!r} is inverted: {parts[0]} > {parts[1]}")
    n_steps = math.floor((stop - start) / step + 1e-9)
    if n_steps + 1 > MAX_POINTS_PER_AXIS:
        raise GridError(f"{name} range {raw!r} has {n_steps + 1} points "
                        f"(limit {MAX_POINTS_PER_AXIS})")
    # computed from integers so 1 worker / many workers see the bit-identical offsets
    values = tuple(round((start + k * step) * scale, 12) for k in range(n_steps + 1))
    return Axis(name, values, step * scale, si)


def single(name: str, value: float = 0.0) -> Axis:
    return Axis(name, (float(value),), 0.0, "rad" if name == "yaw" else "m")


@dataclass(frozen=True)
class Grid:
    """The cartesian product x × y × yaw of offsets (metres, metres, radians)."""

    x: Axis
    y: Axis
    yaw: Axis

    def __post_init__(self) -> None:
        if self.size > MAX_GRID_POINTS:
            raise GridError(f"grid has {self.size} points (limit {MAX_GRID_POINTS})")

    @property
    def shape(self) -> tuple[int, int, int]:
        """(n_yaw, n_y, n_x): the layout of `success_array`."""
        return (self.yaw.size, self.y.size, self.x.size)

    @property
    def size(self) -> int:
        return self.x.size * self.y.size * self.yaw.size

    @property
    def cell_area_m2(self) -> float | None:
        """Area one x-y grid cell stands for; None if x or y has no spacing."""
        if self.x.step <= 0 or self.y.step <= 0:
            return None
        return self.x.step * self.y.step

    def index_of(self, ix: int, iy: int, iyaw: int) -> int:
        return (iyaw * self.y.size + iy) * self.x.size + ix

    def unravel(self, index: int) -> tuple[int, int, int]:
        """Grid index -> (ix, iy, iyaw)."""
        iyaw, rest = divmod(index, self.x.size * self.y.size)
        iy, ix = divmod(rest, self.x.size)
        return ix, iy, iyaw

    def points(self) -> list[tuple[float, float, float]]:
        return [(x, y, yaw) for yaw in self.yaw.values for y in self.y.values
                for x in self.x.values]

    def to_dict(self) -> dict:
        return {"x": self.x.to_dict(), "y": self.y.to_dict(), "yaw": self.yaw.to_dict()}

    @classmethod
    def from_dict(cls, d: dict) -> Grid:
        return cls(Axis.from_dict(d["x"]), Axis.from_dict(d["y"]), Axis.from_dict(d["yaw"]))


def parse_grid(x: str, y: str | None = None, yaw: str | None = None) -> Grid:
    """Grid from CLI strings; y and yaw default to the single value 0."""
    return Grid(parse_range(x, "x"), parse_range(y, "y") if y is not None else single("y"),
                parse_range(yaw, "yaw") if yaw is not None else single("yaw"))
