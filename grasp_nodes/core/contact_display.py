"""What a contact or a taxel looks like on screen (RViz / Foxglove markers), without ROS.

Contacts (`grasp_nodes.core.contact_fusion` link states) become spheres on their link: placed
at the location along the link (the middle of the link while it is unknown, e.g. a piezo-only
contact), coloured by the sources that report them - piezo red, tactile green, deflection
blue, mixed when several agree - and sized by the force estimate. Taxels become spheres at
their place on the link, coloured from blue (unloaded) to red (`full_scale_n`) by the load
since the scene began (a barometer reads ~100 kPa of air: the first reading of each taxel in
a scene is its zero, as the contact detector's tactile baseline).

Positions are in the URDF link frame (`grasp_nodes.core.urdf.link_axis`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.hand_port import HandInfo
from grasp_nodes.core.urdf import Vec3, link_axis

RGBA = tuple[float, float, float, float]
SOURCE_RGB: dict[str, tuple[float, float, float]] = {
    "piezo": (1.0, 0.0, 0.0), "tactile": (0.0, 1.0, 0.0), "deflection": (0.0, 0.0, 1.0)}
UNKNOWN_SOURCE_RGB = (1.0, 1.0, 1.0)


@dataclass(frozen=True)
class DisplayScale:
    """Marker sizes (m) and the force scale; every number finite and positive."""

    min_size_m: float = 0.008  # an unknown or zero force still shows
    max_size_m: float = 0.04
    metres_per_newton: float = 0.01
    taxel_size_m: float = 0.008
    taxel_full_scale_n: float = 1.0  # the MPL115A2 taxel saturates near 0.9 N (docs/status.md)

    def __post_init__(self) -> None:
        for name in ("min_size_m", "max_size_m", "metres_per_newton", "taxel_size_m",
                     "taxel_full_scale_n"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"display {name} must be finite and > 0, got {value}")
        if self.max_size_m < self.min_size_m:
            raise ConfigError("display max_size_m must be >= min_size_m")


def source_colour(sources: Sequence[str] | frozenset[str], alpha: float = 0.85) -> RGBA:
    """Mean colour of the reporting sources (white for a contact no known source reports)."""
    rgbs = [SOURCE_RGB[s] for s in sources if s in SOURCE_RGB]
    if not rgbs:
        return (*UNKNOWN_SOURCE_RGB, alpha)
    n = len(rgbs)
    r, g, b = (sum(c[k] for c in rgbs) / n for k in range(3))
    peak = max(r, g, b)  # mixed colours as bright as the pure ones
    return (r / peak, g / peak, b / peak, alpha)


def contact_size(force_n: float, scale: DisplayScale) -> float:
    """Sphere diameter (m) of a contact of ``force_n`` (NaN: unknown -> the minimum)."""
    if not math.isfinite(force_n) or force_n <= 0.0:
        return scale.min_size_m
    return min(scale.max_size_m, scale.min_size_m + scale.metres_per_newton * force_n)


def pad_surface(model: str, link: str, hand: HandInfo) -> Vec3:
    """Offset from a link's axis to its sensing surface, in the link frame: an i-HY finger's
    taxel strip faces the palm centre (-x, closing side) half a finger thickness out
    (core/urdf.py geometry); the i-HY palm's strip lies on its surface (y = 0); other links
    are drawn on their axis."""
    if model == "ihy" and link != "palm":
        return (-float(hand.params["finger_thickness_m"]) / 2.0, 0.0, 0.0)
    return (0.0, 0.0, 0.0)


def point_on_link(model: str, link: str, along_m: float,
                  surface: Vec3 = (0.0, 0.0, 0.0)) -> Vec3:
    """Point ``along_m`` along link ``link`` of a hand of ``model`` (plus ``surface``), in its
    URDF link frame."""
    ax, ay, az = link_axis(model, link)
    sx, sy, sz = surface
    return (sx + ax * along_m, sy + ay * along_m, sz + az * along_m)


def contact_point(model: str, link: str, location_along_link: float,
                  link_length_m: float, surface: Vec3 = (0.0, 0.0, 0.0)) -> Vec3:
    """Where a contact is drawn: its location, or the middle of the link when unknown."""
    along = location_along_link if math.isfinite(location_along_link) else link_length_m / 2
    return point_on_link(model, link, along, surface)


def load_colour(force_n: float, full_scale_n: float, alpha: float = 0.9) -> RGBA:
    """Blue (0 N) through purple to red (full scale and above); grey for a bad reading."""
    if not math.isfinite(force_n):
        return (0.5, 0.5, 0.5, alpha)
    u = min(1.0, max(0.0, force_n / full_scale_n))
    return (u, 0.0, 1.0 - u, alpha)


class TaxelZero:
    """Per-taxel zero: the first reading of each taxel since `reset` (a scene's start)."""

    def __init__(self) -> None:
        self._zero: dict[str, float] = {}

    def reset(self) -> None:
        self._zero.clear()

    def loads(self, pressures_pa: Mapping[str, float], newton_per_pa: float) -> dict[str, float]:
        """Load (N) of each taxel: (pressure - its zero) * newton_per_pa; non-finite readings
        give NaN and do not become a zero."""
        out = {}
        for name, value in pressures_pa.items():
            if not math.isfinite(value):
                out[name] = math.nan
                continue
            zero = self._zero.setdefault(name, value)
            out[name] = (value - zero) * newton_per_pa
        return out
