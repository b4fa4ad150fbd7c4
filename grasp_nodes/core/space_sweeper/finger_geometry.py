"""Finger links as solids, their forward-facing (contact) surface, and finger kinematics.

Thesis §4.3.2: the finger surface is localised "using joint sensors and a kinematic model" and
"any space inside the finger cannot contain the object"; §4.3.3 Alg. 1 l.3: on contact the
"voxels containing the forward-facing surface of finger" form the possible-contact set.

Link frame: x along the link from its base (joint) to its tip, y the pad normal (the side the
joint flexes towards, i.e. the forward-facing side), z (3D) the flexion axis. Both solids are
convex, so a cell lies inside one iff all its corners do; signed distances are exact Euclidean
(negative inside), so a cell whose centre is farther than its circumradius is disjoint.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from grasp_nodes.core.errors import MapError


def _corner_offsets(dims: int) -> np.ndarray:
    k = np.arange(1 << dims)
    return np.stack([((k >> a) & 1) * 2 - 1 for a in range(dims)], axis=1).astype(float)


@dataclass(frozen=True)
class Capsule:
    """Segment base→tip swept by a disc/sphere of `radius` (2D: a rounded rectangle)."""

    name: str
    base: np.ndarray
    tip: np.ndarray
    radius: float
    forward: np.ndarray  # unit pad normal, perpendicular to the axis

    @property
    def dims(self) -> int:
        return int(self.base.shape[0])

    def sdf(self, p: np.ndarray) -> np.ndarray:
        ab = self.tip - self.base
        t = np.clip(((p - self.base) @ ab) / float(ab @ ab), 0.0, 1.0)
        return np.linalg.norm(p - self.base - t[:, None] * ab, axis=1) - self.radius

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        return (np.minimum(self.base, self.tip) - self.radius,
                np.maximum(self.base, self.tip) + self.radius)

    def forward_mask(self, centres: np.ndarray, reach: np.ndarray) -> np.ndarray:
        """Cells (centre, circumradius) that may hold points of the forward surface: the pad
        half {(p-base)·forward >= 0} beyond the base, which includes the front of the tip cap."""
        rel = centres - self.base
        axis = (self.tip - self.base) / np.linalg.norm(self.tip - self.base)
        return (rel @ self.forward >= -reach) & (rel @ axis >= -reach)


@dataclass(frozen=True)
class Box:
    """Rectangular link: x in [0, length], y in ±thickness/2, z in ±width/2 of its frame."""

    name: str
    origin: np.ndarray  # link frame origin (the joint) in the map frame
    rotation: np.ndarray  # columns: link x (axis), y (pad normal), z
    length: float
    thickness: float
    width: float = 0.0  # 3D only

    @property
    def dims(self) -> int:
        return int(self.origin.shape[0])

    @property
    def forward(self) -> np.ndarray:
        return self.rotation[:, 1]

    def _half(self) -> np.ndarray:
        h = [0.5 * self.length, 0.5 * self.thickness]
        return np.array(h + ([0.5 * self.width] if self.dims == 3 else []))

    def _local(self, p: np.ndarray) -> np.ndarray:
        q = (p - self.origin) @ self.rotation
        q[:, 0] -= 0.5 * self.length
        return q

    def sdf(self, p: np.ndarray) -> np.ndarray:
        q = np.abs(self._local(p)) - self._half()
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
        return outside + np.minimum(np.max(q, axis=1), 0.0)

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        corners = _corner_offsets(self.dims) * self._half()
        corners[:, 0] += 0.5 * self.length
        world = corners @ self.rotation.T + self.origin
        return world.min(axis=0), world.max(axis=0)

    def forward_mask(self, centres: np.ndarray, reach: np.ndarray) -> np.ndarray:
        """Cells that may hold points of the pad face (+y) or the tip face (+x)."""
        q = self._local(centres)
        h = self._half()
        return (q[:, 1] >= h[1] - reach) | (q[:, 0] >= h[0] - reach)


Link = Capsule | Box


@dataclass(frozen=True)
class FingerPose:
    """The links of one finger at one instant, in the map frame."""

    links: tuple[Link, ...]

    @property
    def dims(self) -> int:
        return self.links[0].dims

    def names(self) -> tuple[str, ...]:
        return tuple(link.name for link in self.links)

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        boxes = [link.aabb() for link in self.links]
        return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)

    def sdf(self, p: np.ndarray) -> np.ndarray:
        """Signed distance to the union of the links."""
        return np.min([link.sdf(p) for link in self.links], axis=0)

    def validate(self) -> None:
        dims = self.dims
        for link in self.links:
            if isinstance(link, Capsule):
                arrays = (link.base, link.tip, link.forward)
                scalars = [link.radius]
            else:
                arrays = (link.origin, link.rotation)
                scalars = [link.length, link.thickness] + ([link.width] if link.dims == 3 else [])
            if not all(math.isfinite(float(v)) for a in arrays for v in a.flat) or not all(
                    math.isfinite(v) for v in scalars):
                raise MapError(f"finger link {link.name!r} has a non-finite pose or size")
            if link.dims != dims:
                raise MapError("finger links disagree on dimension")
            if min(scalars) <= 0.0:
                raise MapError(f"finger link {link.name!r} has a non-positive size")
            if isinstance(link, Capsule) and all(  # np.allclose(base, tip), on floats: cheaper
                    abs(b - t) <= 1e-8 + 1e-5 * abs(t)
                    for b, t in zip(link.base.tolist(), link.tip.tolist(), strict=True)):
                raise MapError(f"finger link {link.name!r} has zero length")


def cell_inside(link: Link, centres: np.ndarray, half: np.ndarray,
                d: np.ndarray | None = None) -> np.ndarray:
    """Cells (centres, half edge lengths) lying entirely inside a convex link; `d` = the link's
    signed distance at the centres when already known."""
    dims = centres.shape[1]
    reach = half * np.sqrt(dims)
    if d is None:
        d = link.sdf(centres)
    inside = d <= -reach
    band = np.flatnonzero(~inside & (d < reach))
    if band.size:
        corners = centres[band, None, :] + _corner_offsets(dims)[None] * half[band, None, None]
        dc = link.sdf(corners.reshape(-1, dims)).reshape(band.size, -1)
        inside[band] = np.all(dc <= 0.0, axis=1)
    return inside


def _aabb_gap(link: Link, centres: np.ndarray) -> np.ndarray:
    """Euclidean distance from each point to the link's bounding box: a lower bound of sdf."""
    lo, hi = link.aabb()
    return np.linalg.norm(np.maximum(np.maximum(lo - centres, centres - hi), 0.0), axis=1)


def _classify_numpy(finger: FingerPose, centres: np.ndarray, half: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Reference classification (pure numpy). Cells farther from a link's bounding box than
    their circumradius (plus rounding slack) cannot touch it and skip the exact distance."""
    reach = half * np.sqrt(centres.shape[1])
    inside = np.zeros(centres.shape[0], bool)
    touches = np.zeros(centres.shape[0], bool)
    slack = _rounding_slack(finger, centres)
    for link in finger.links:
        cand = np.flatnonzero(_aabb_gap(link, centres) <= reach + slack)
        if not cand.size:
            continue
        d = link.sdf(centres[cand])
        near = d < reach[cand]
        touches[cand[near]] = True
        sel = near & ~inside[cand]
        idx = cand[sel]
        if idx.size:
            inside[idx] = cell_inside(link, centres[idx], half[idx], d[sel])
    return inside, touches


SLACK_EPS = 1024.0 * float(np.finfo(float).eps)


def _rounding_slack(finger: FingerPose, centres: np.ndarray) -> float:
    """Bound on the rounding error of a signed distance here (m), with a wide safety factor:
    decisions farther than this from their threshold are the same in any evaluation order."""
    scale = 1.0 + float(np.max(np.abs(centres), initial=0.0))
    return SLACK_EPS * max(scale, compiled_links(finger)[2])


_compiled_cache: list = [None, None]  # [finger, links] of the last finger (one per update)


def compiled_links(finger: FingerPose) -> tuple[np.ndarray, np.ndarray, float]:
    """(kinds, table, scale) of a finger for the compiled kernels, cached for the last finger;
    scale = 1 + the largest coordinate of the links' bounding boxes (for the rounding slack)."""
    if _compiled_cache[0] is not finger:
        kinds, table = _link_table(finger)
        boxes = table[:, 16:22]  # the links' bounding boxes (0 in the unused 2D column)
        _compiled_cache[:] = [finger, (kinds, table, 1.0 + float(np.max(np.abs(boxes))))]
    return _compiled_cache[1]


def _link_table(finger: FingerPose) -> tuple[np.ndarray, np.ndarray]:
    """Links as rows for the compiled kernel: kind (0 capsule, 1 box) and 22 parameters.
    Capsule: base[0:3], ab[3:6], ab·ab [6], radius [7]. Box: origin[0:3], rotation row-major
    [3:12], length [12], half extents [13:16]. Both: bounding box lo [16:19], hi [19:22].
    Unused coordinates (2D) are 0."""
    kinds = np.zeros(len(finger.links), np.int64)
    table = np.zeros((len(finger.links), 22))
    dims = finger.dims
    for i, link in enumerate(finger.links):
        lo, hi = link.aabb()
        table[i, 16:16 + dims], table[i, 19:19 + dims] = lo, hi
        if isinstance(link, Capsule):
            ab = link.tip - link.base
            table[i, 0:dims], table[i, 3:3 + dims] = link.base, ab
            table[i, 6], table[i, 7] = float(ab @ ab), link.radius
        else:
            kinds[i] = 1
            rot = np.zeros((3, 3))
            rot[:dims, :dims] = link.rotation
            table[i, 0:dims], table[i, 3:12] = link.origin, rot.ravel()
            table[i, 12], table[i, 13:13 + dims] = link.length, link._half()
    return kinds, table


def _sdf_scalar(kind, row, dims, x0, x1, x2):  # pragma: no cover - compiled
    """Signed distance of one point to one link (same formulas as Capsule.sdf / Box.sdf)."""
    p0, p1, p2 = x0 - row[0], x1 - row[1], x2 - row[2]
    if kind == 0:
        t = (p0 * row[3] + p1 * row[4] + p2 * row[5]) / row[6]
        t = min(max(t, 0.0), 1.0)
        e0, e1, e2 = p0 - t * row[3], p1 - t * row[4], p2 - t * row[5]
        return np.sqrt(e0 * e0 + e1 * e1 + e2 * e2) - row[7]
    q0 = abs(p0 * row[3] + p1 * row[6] + p2 * row[9] - 0.5 * row[12]) - row[13]
    q1 = abs(p0 * row[4] + p1 * row[7] + p2 * row[10]) - row[14]
    qm = max(q0, q1)
    m0, m1 = max(q0, 0.0), max(q1, 0.0)
    out = m0 * m0 + m1 * m1
    if dims == 3:
        q2 = abs(p0 * row[5] + p1 * row[8] + p2 * row[11]) - row[15]
        qm = max(qm, q2)
        m2 = max(q2, 0.0)
        out += m2 * m2
    return np.sqrt(out) + min(qm, 0.0)


ALL_LINKS = -1  # link mask of every link (bit k = link k; links from 63 on are always tested)
CHILD_MARGIN = 4.0  # in units of the slack: a link this far beyond a cell is beyond its children


def classify_masked(kinds, table, dims, x0, x1, x2, h, slack, mask, deep
                    ):  # pragma: no cover - compiled
    """One cell (centre x, half edge h) against the links in `mask`: (inside, touches, unsure,
    child mask, deep hit); unsure = some distance fell within `slack` of its threshold, deep
    hit = some tested link's signed distance at the centre is <= `deep` (links not tested
    lie farther than the circumradius).

    The decisions are those of `_classify_numpy` provided every link left out of `mask` lies
    beyond the cell by more than its circumradius plus the slack. The child mask drops the
    links lying beyond this cell by its circumradius plus `CHILD_MARGIN` slacks (by their
    bounding box or their distance): signed distances are 1-Lipschitz and a child's centre
    is its own circumradius from this one's, so such a link lies beyond every descendant by
    its circumradius plus more than one slack — testing it there could neither set touches
    nor unsure, so leaving it out changes nothing.

    The corner test of a cell whose centre is inside a capsule tries first the corner on the
    side the surface is nearest (the direction from the axis to the centre): a cell that
    straddles the surface is then refuted by one corner instead of several. The result does
    not depend on the order — the cell is inside iff no corner is outside; a corner refuting
    it by more than the slack settles it whatever the corners not tried would have flagged."""
    reach = h * np.sqrt(float(dims))
    ins = False
    tch = False
    uns = False
    child = mask
    hit = False
    far = (reach + 2.0 * slack) ** 2
    for k in range(kinds.shape[0]):
        bit = np.int64(1) << np.int64(min(k, 63))
        if k < 63 and (mask & bit) == 0:
            continue
        row = table[k]  # bounding box first: the distance to it is a lower bound of sdf
        e0 = max(row[16] - x0, x0 - row[19], 0.0)
        e1 = max(row[17] - x1, x1 - row[20], 0.0)
        e2 = max(row[18] - x2, x2 - row[21], 0.0)
        if e0 * e0 + e1 * e1 + e2 * e2 > far:
            if k < 63:
                child &= ~bit
            continue
        capsule = kinds[k] == 0
        if capsule:  # _sdf_scalar's capsule distance, keeping the offset from the axis
            p0, p1, p2 = x0 - row[0], x1 - row[1], x2 - row[2]
            t = min(max((p0 * row[3] + p1 * row[4] + p2 * row[5]) / row[6], 0.0), 1.0)
            g0, g1, g2 = p0 - t * row[3], p1 - t * row[4], p2 - t * row[5]
            d = np.sqrt(g0 * g0 + g1 * g1 + g2 * g2) - row[7]
        else:
            g0, g1, g2 = 0.0, 0.0, 0.0
            d = _sdf_scalar(kinds[k], row, dims, x0, x1, x2)
        if d <= deep:
            hit = True
        if k < 63 and d >= reach + CHILD_MARGIN * slack:
            child &= ~bit
        if abs(d - reach) <= slack:
            uns = True
        if d >= reach:
            continue
        tch = True
        if ins:
            continue
        if abs(d + reach) <= slack:
            uns = True
        if d <= -reach:
            ins = True
            continue
        if d > slack:  # centre outside: distance to a convex solid is convex, so some corner
            continue  # is at least as far out, and the corner test below would fail
        # corner tried first: towards the surface (capsules), else corner 0
        first = (g0 > 0.0) + 2 * (g1 > 0.0) + (4 * (g2 > 0.0) if dims == 3 else 0)
        # a capsule corner compares its squared distance from the axis with (radius ± slack)²
        # instead of taking a square root (the same three outcomes, up to rounding far inside
        # the slack)
        r = row[7]
        out2 = (r + slack) * (r + slack)
        in2 = (r - slack) * (r - slack) if r > slack else -1.0
        all_in = True  # a convex solid holds the cell iff it holds all its corners
        for j in range(1 << dims):
            c = first if j == 0 else (j - 1 if j <= first else j)
            y0 = x0 + (h if c & 1 else -h)
            y1 = x1 + (h if c & 2 else -h)
            y2 = (x2 + (h if c & 4 else -h)) if dims == 3 else 0.0
            if capsule:
                q0, q1, q2 = y0 - row[0], y1 - row[1], y2 - row[2]
                t = min(max((q0 * row[3] + q1 * row[4] + q2 * row[5]) / row[6], 0.0), 1.0)
                q0, q1, q2 = q0 - t * row[3], q1 - t * row[4], q2 - t * row[5]
                e2 = q0 * q0 + q1 * q1 + q2 * q2
                if e2 > out2:
                    all_in = False
                    break
                if e2 > in2:
                    uns = True
                    if e2 > r * r:
                        all_in = False
                continue
            dc = _sdf_scalar(kinds[k], row, dims, y0, y1, y2)
            if dc > slack:
                all_in = False
                break
            if dc > -slack:
                uns = True
                if dc > 0.0:
                    all_in = False
        ins = all_in
    return ins, tch, uns, child, hit


def classify_one(kinds, table, dims, x0, x1, x2, h, slack):  # pragma: no cover - compiled
    """One cell against every link: (inside, touches, unsure) of `classify_masked`."""
    ins, tch, uns, _, _ = classify_masked(kinds, table, dims, x0, x1, x2, h, slack, ALL_LINKS,
                                          -np.inf)
    return ins, tch, uns


def _classify_kernel(centres, half, kinds, table, slack, inside, touches, unsure
                     ):  # pragma: no cover - compiled
    """`classify_one` over arrays of cells."""
    dims = centres.shape[1]
    for i in range(centres.shape[0]):
        x2 = centres[i, 2] if dims == 3 else 0.0
        inside[i], touches[i], unsure[i] = classify_one(
            kinds, table, dims, centres[i, 0], centres[i, 1], x2, half[i], slack)


try:  # optional JIT (numba); without it the numpy reference does the same work, slower
    import numba

    _sdf_scalar = numba.njit(cache=True, inline="always")(_sdf_scalar)
    classify_masked = numba.njit(cache=True, inline="always")(classify_masked)
    classify_one = numba.njit(cache=True, inline="always")(classify_one)
    _classify_kernel = numba.njit(cache=True)(_classify_kernel)
    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - depends on the environment
    HAVE_NUMBA = False
USE_NUMBA = HAVE_NUMBA  # switch (tests compare both paths)


def classify_cells(
    finger: FingerPose, centres: np.ndarray, half: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(inside any link, touches some link) per cell; inside cells are also touching.

    A cell touches a link when the link's signed distance at its centre is below its
    circumradius, and is inside when it lies inside the link's solid (all corners inside)."""
    if not USE_NUMBA or centres.shape[0] < 64:
        return _classify_numpy(finger, centres, half)
    n = centres.shape[0]
    inside, touches, unsure = np.empty(n, bool), np.empty(n, bool), np.empty(n, bool)
    kinds, table, link_scale = compiled_links(finger)
    slack = SLACK_EPS * max(link_scale, 1.0 + float(np.max(np.abs(centres), initial=0.0)))
    _classify_kernel(np.ascontiguousarray(centres, float), np.ascontiguousarray(half, float),
                     kinds, table, slack, inside, touches, unsure)
    redo = np.flatnonzero(unsure)
    if redo.size:
        inside[redo], touches[redo] = _classify_numpy(finger, centres[redo], half[redo])
    return inside, touches


def _grid(length: float, spacing: float) -> np.ndarray:
    """Evenly spaced values over [0, length], both ends included, gaps <= spacing."""
    return np.linspace(0.0, length, max(2, int(np.ceil(length / spacing - 1e-9)) + 1))


def covering_radius(dims: int, spacing: float) -> float:
    """Every point of a surface sampled by `forward_surface_points` at `spacing` lies within
    this distance of some sample: spacing / 2 on 2D curves, spacing / sqrt(2) on 3D surfaces."""
    return 0.5 * spacing if dims == 2 else spacing / np.sqrt(2.0)


def forward_surface_points(link: Link, spacing: float) -> np.ndarray:
    """Points on the link's forward-facing surface (the part `forward_mask` keeps: capsule
    pad half and the front of its tip cap; box pad and tip faces), within `covering_radius`
    of every point of it. Lets a contact set be narrowed below its cells: once every sample of
    a cell is swept by at least the radius, so is the surface in it."""
    if link.dims == 2:
        if isinstance(link, Capsule):
            ab = link.tip - link.base
            length = float(np.linalg.norm(ab))
            axis = ab / length
            f = link.forward
            pad = link.base + f * link.radius + _grid(length, spacing)[:, None] * axis
            ang = _grid(0.5 * np.pi, spacing / link.radius)
            cap = link.tip + link.radius * (np.cos(ang)[:, None] * f + np.sin(ang)[:, None]
                                            * axis)
            return np.concatenate([pad, cap])
        h = 0.5 * link.thickness
        pad = np.column_stack([_grid(link.length, spacing), np.full_like(
            _grid(link.length, spacing), h)])
        y = _grid(link.thickness, spacing) - h
        tip = np.column_stack([np.full_like(y, link.length), y])
        return np.concatenate([pad, tip]) @ link.rotation.T + link.origin
    if isinstance(link, Capsule):
        ab = link.tip - link.base
        length = float(np.linalg.norm(ab))
        axis = ab / length
        f = link.forward
        b = np.cross(axis, f)
        r = link.radius
        t = _grid(length, spacing)
        phi = _grid(np.pi, spacing / r) - 0.5 * np.pi
        ring = np.cos(phi)[:, None] * f + np.sin(phi)[:, None] * b  # [n_phi, 3]
        side = link.base + t[:, None, None] * axis + r * ring[None]
        caps = []  # quarter sphere, rings spaced `spacing / sqrt 2`: within the covering radius
        fine = spacing / np.sqrt(2.0)
        for psi in _grid(0.5 * np.pi, fine / r):
            ph = _grid(np.pi, fine / max(r * np.cos(psi), 1e-12)) - 0.5 * np.pi
            u = (np.cos(psi) * (np.cos(ph)[:, None] * f + np.sin(ph)[:, None] * b)
                 + np.sin(psi) * axis)
            caps.append(link.tip + r * u)
        return np.concatenate([side.reshape(-1, 3), *caps])
    h = link._half()
    xs, ys, zs = (_grid(link.length, spacing), _grid(link.thickness, spacing) - h[1],
                  _grid(link.width, spacing) - h[2])
    pad = np.stack(np.meshgrid(xs, [h[1]], zs, indexing="ij"), -1).reshape(-1, 3)
    tip = np.stack(np.meshgrid([link.length], ys, zs, indexing="ij"), -1).reshape(-1, 3)
    return np.concatenate([pad, tip]) @ link.rotation.T + link.origin


def _rot2(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def _rotz(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class FingerModel:
    """A serial finger whose joints all flex about the base frame's z axis (planar or spatial).

    Link i is `shape` with length `link_lengths[i]` and half thickness `link_radii[i]`
    (the capsule radius; a box is 2*radius thick and `link_widths[i]` wide in 3D).
    """

    link_lengths: tuple[float, ...] = (0.060, 0.050)
    link_radii: tuple[float, ...] = (0.005, 0.005)
    link_names: tuple[str, ...] = ("proximal", "distal")
    shape: str = "capsule"
    link_widths: tuple[float, ...] = field(default=())

    def __post_init__(self) -> None:
        n = len(self.link_lengths)
        if len(self.link_radii) != n or len(self.link_names) != n:
            raise MapError("link_lengths, link_radii and link_names must have the same length")
        if self.shape not in ("capsule", "box"):
            raise MapError(f"unknown link shape {self.shape!r} (capsule | box)")
        sizes = np.asarray(self.link_lengths + self.link_radii + tuple(self.link_widths), float)
        if not np.all(np.isfinite(sizes)) or np.any(sizes <= 0.0):
            raise MapError("link lengths, radii and widths must be finite and > 0")

    @classmethod
    def from_hand_info(cls, hand, finger: str, radius_m: float, **kw) -> FingerModel:
        """Link lengths (proximal→distal) of one finger of a `HandInfo`."""
        links = sorted((lk for lk in hand.links if lk.finger == finger), key=lambda lk: lk.index)
        if not links:
            raise MapError(f"hand {hand.name!r} has no finger {finger!r}")
        return cls(link_lengths=tuple(lk.length_m for lk in links),
                   link_radii=(radius_m,) * len(links),
                   link_names=tuple(lk.name for lk in links), **kw)

    def pose(self, base_pose, joint_angles: Sequence[float]) -> FingerPose:
        """Forward kinematics from the hand's own state (§4.3.2): a base pose — 2D (x, y, yaw)
        or 3D a 4x4 map←base transform — and joint angles in rad (joint sensors)."""
        q = np.asarray(joint_angles, float).reshape(-1)
        if q.shape[0] != len(self.link_lengths) or not np.all(np.isfinite(q)):
            raise MapError(f"need {len(self.link_lengths)} finite joint angles, got {q}")
        base = np.asarray(base_pose, float)
        if not np.all(np.isfinite(base)):
            raise MapError("finger base pose is not finite")
        if base.shape == (3,):
            origin, rot, dims = base[:2].copy(), _rot2(base[2]), 2
        elif base.shape == (4, 4):
            origin, rot, dims = base[:3, 3].copy(), base[:3, :3], 3
        else:
            raise MapError(f"base pose must be (x, y, yaw) or a 4x4 transform, got {base.shape}")
        links: list[Link] = []
        cum = 0.0
        for i, length in enumerate(self.link_lengths):
            cum += q[i]
            r_i = rot @ (_rot2(cum) if dims == 2 else _rotz(cum))
            tip = origin + r_i[:, 0] * length
            links.append(self._link(i, origin, tip, r_i, dims))
            origin = tip
        return FingerPose(tuple(links))

    def _link(self, i: int, origin, tip, r_i, dims) -> Link:
        name, radius = self.link_names[i], self.link_radii[i]
        if self.shape == "capsule":
            return Capsule(name, origin, tip, radius, r_i[:, 1].copy())
        if dims == 3 and len(self.link_widths) != len(self.link_lengths):
            raise MapError("a 3D box finger needs one width per link (link_widths)")
        width = self.link_widths[i] if dims == 3 else 0.0
        return Box(name, origin, r_i, self.link_lengths[i], 2.0 * radius, width)
