"""Adaptive quadtree (dims=2) / octree (dims=3) stored as a flat, Morton-ordered leaf table.

Thesis §4.3.4: "the entire region is initialized as a single square pixel. Then, any pixel
containing the finger surface is divided into four subpixels, and the process is repeated on any
subpixels still containing the finger surface until a lower bound is reached" (1 mm there).

Representation (no Python object per node): the leaves partition the root cube; each leaf is a
row of parallel numpy arrays sorted by `codes`, the Morton code of its minimum corner in units of
the minimum node size. A leaf at depth `level` spans 2**(depth - level) minimum cells per axis and
covers the contiguous Morton range [code, code + span**dims). Inner nodes are implicit: with
2**dims children per inner node there are (n_leaves - 1) / (2**dims - 1) of them.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from grasp_nodes.core.errors import MapError
from grasp_nodes.core.space_sweeper.cell_states import (  # noqa: F401 (re-exported)
    CONTACT,
    EMPTY,
    POSSIBLE_CONTACT,
    STATE_NAMES,
    UNEXPLORED,
)
from grasp_nodes.core.space_sweeper.tree_kernels import KERNELS, kernels_on

MAX_DEPTH = {2: 31, 3: 21}  # Morton codes must fit in 63 bits
# Finest cells a map may ask for. A finger sweep refines the swept region's boundary down to
# this size, so the cost of one update grows as size**-(dims-1). Measured with a 110 mm
# two-link finger (§4.3.4 scale), warm: 2D ~2 ms at 2 mm, ~7 ms at 1 mm, ~40 ms at 0.1 mm,
# ~0.9 s at 10 µm; 3D ~50 ms at 1 mm, ~0.4 s at 0.25 mm. The floors keep one update near
# 50 ms, so the mapper node still answers its services behind a full queue of lockstep ticks
# (200 x 50 ms = 10 s; at 10 µm it took minutes and the fuzz saw ~/set_target_volume go
# unanswered). §4.3.4 mapped at 1 mm, the tracker's resolution.
MIN_NODE_SIZE_M = {2: 1e-4, 3: 1e-3}
_RANGE_LEVELS = 3  # overlap search cuts the box into pieces up to 2**3 per axis finer than it

# classify(centres [n, dims], half_sizes [n]) -> (inside [n] bool, touches [n] bool)
Classifier = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


def _part1by1(x: np.ndarray) -> np.ndarray:
    x = x.astype(np.uint64) & np.uint64(0xFFFFFFFF)
    x = (x | (x << np.uint64(16))) & np.uint64(0x0000FFFF0000FFFF)
    x = (x | (x << np.uint64(8))) & np.uint64(0x00FF00FF00FF00FF)
    x = (x | (x << np.uint64(4))) & np.uint64(0x0F0F0F0F0F0F0F0F)
    x = (x | (x << np.uint64(2))) & np.uint64(0x3333333333333333)
    return (x | (x << np.uint64(1))) & np.uint64(0x5555555555555555)


def _part1by2(x: np.ndarray) -> np.ndarray:
    x = x.astype(np.uint64) & np.uint64(0x1FFFFF)
    x = (x | (x << np.uint64(32))) & np.uint64(0x1F00000000FFFF)
    x = (x | (x << np.uint64(16))) & np.uint64(0x1F0000FF0000FF)
    x = (x | (x << np.uint64(8))) & np.uint64(0x100F00F00F00F00F)
    x = (x | (x << np.uint64(4))) & np.uint64(0x10C30C30C30C30C3)
    return (x | (x << np.uint64(2))) & np.uint64(0x1249249249249249)


def morton_encode(ijk: np.ndarray) -> np.ndarray:
    """Morton (Z-order) codes of integer cell coordinates [n, dims]."""
    ijk = np.asarray(ijk)
    if ijk.shape[1] == 2:
        return _part1by1(ijk[:, 0]) | (_part1by1(ijk[:, 1]) << np.uint64(1))
    return (
        _part1by2(ijk[:, 0])
        | (_part1by2(ijk[:, 1]) << np.uint64(1))
        | (_part1by2(ijk[:, 2]) << np.uint64(2))
    )


def _child_offsets(dims: int) -> np.ndarray:
    """Child k's offset (in child spans) in Morton order: bit a of k is the offset on axis a."""
    k = np.arange(1 << dims)
    return np.stack([(k >> a) & 1 for a in range(dims)], axis=1)


class SpatialTree:
    """Region tree over an axis-aligned target volume; leaf states as in MapSnapshot."""

    def __init__(self, dims: int, volume_min, volume_max, min_node_size: float = 0.001):
        self.dims, self.volume_min, self.volume_max, self.min_node_size, self.depth = (
            validate_volume(dims, volume_min, volume_max, min_node_size)
        )
        self.n_cells = np.ceil(
            (self.volume_max - self.volume_min) / self.min_node_size - 1e-9
        ).astype(np.int64)  # minimum cells per axis that the volume touches
        self._offsets = _child_offsets(dims)
        # largest |coordinate| of the root cube, for the compiled descent's rounding slack
        self._root_extent = float(np.max(np.abs(np.concatenate(
            [self.volume_min, self.volume_min + self.root_size]))))
        self.clear()

    # ---- storage ---------------------------------------------------------------------------
    def clear(self) -> None:
        """One root leaf, UNEXPLORED (Algorithm 1 line 1)."""
        idx_dtype = np.uint16 if self.depth <= 16 else np.uint32
        self.codes = np.zeros(1, np.uint64)
        self.levels = np.zeros(1, np.uint8)
        self.states = np.zeros(1, np.uint8)
        self.ijk = np.zeros((1, self.dims), idx_dtype)
        self._buf: tuple | None = None  # capacity buffers behind the table (compiled path)
        self._views: tuple = ()
        self._base = 0  # first table row in the buffers

    def _reserve(self, rows: int) -> tuple:
        """Buffers with room for the table to grow to `rows` rows in place, behind which the
        table is rows [_base, _base + n_leaves).

        The compiled updates edit the table in place (splice, compaction) instead of copying
        it; the table attributes are views of these buffers. The spare rows are split between
        both ends, so an update can shift whichever side of its changes is shorter. Whoever
        assigns new arrays to the attributes (loading, the numpy path) simply makes the
        buffers stale: they are rebuilt from the current arrays on the next call."""
        current = (self.codes, self.levels, self.states, self.ijk)
        stale = self._buf is None or any(a is not b for a, b in zip(current, self._views,
                                                                     strict=False))
        if stale or self._base + rows > self._buf[0].shape[0]:
            n = self.n_leaves
            spare = rows // 8 + 256  # room for a few updates without reallocating
            front = spare // 2
            cap = rows + spare
            buf = (np.empty(cap, np.uint64), np.empty(cap, np.uint8), np.empty(cap, np.uint8),
                   np.empty((cap, self.dims), self.ijk.dtype))
            for b, a in zip(buf, current, strict=True):
                b[front:front + n] = a
            self._buf = buf
            self._set_rows(front, n)
        return self._buf

    def _set_rows(self, base: int, n: int) -> None:
        """Make the table rows [base, base + n) of the buffers."""
        b = self._buf
        self._base = base
        self.codes, self.levels, self.states, self.ijk = (
            b[0][base:base + n], b[1][base:base + n], b[2][base:base + n], b[3][base:base + n])
        self._views = (self.codes, self.levels, self.states, self.ijk)

    @property
    def root_size(self) -> float:
        return self.min_node_size * float(1 << self.depth)

    @property
    def n_leaves(self) -> int:
        return int(self.codes.size)

    @property
    def n_inner(self) -> int:
        return (self.n_leaves - 1) // ((1 << self.dims) - 1)

    def memory_bytes(self) -> int:
        """Bytes of the leaf table, including the spare capacity of its buffers."""
        current = (self.codes, self.levels, self.states, self.ijk)
        if self._buf is not None and all(a is b for a, b in zip(current, self._views,
                                                                strict=False)):
            current = self._buf
        return int(sum(a.nbytes for a in current))

    def spans(self, levels: np.ndarray | None = None) -> np.ndarray:
        """Edge length of leaves in minimum cells."""
        lv = self.levels if levels is None else levels
        return np.left_shift(1, self.depth - lv.astype(np.int64))

    def geometry(self, ijk: np.ndarray, levels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Centres [n, dims] (m) and half edge lengths [n] (m) of cells."""
        span = self.spans(levels).astype(float)
        centres = self.volume_min + (ijk.astype(float) + 0.5 * span[:, None]) * self.min_node_size
        return centres, 0.5 * span * self.min_node_size

    def in_volume_mask(self) -> np.ndarray:
        """Leaves that overlap the target volume (the root cube may stick out of it)."""
        return np.all(self.ijk.astype(np.int64) < self.n_cells, axis=1)

    # ---- queries ---------------------------------------------------------------------------
    def point_cells(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Minimum-cell coordinates of points and a mask of the points inside the volume."""
        p = np.atleast_2d(np.asarray(points, float))
        if p.shape[1] != self.dims:
            raise MapError(f"points must have {self.dims} coordinates, got shape {p.shape}")
        rel = (p - self.volume_min) / self.min_node_size
        ok = np.all(np.isfinite(rel), axis=1)
        ok &= np.all((p >= self.volume_min) & (p <= self.volume_max), axis=1)
        cells = np.zeros_like(rel, dtype=np.int64)
        cells[ok] = np.minimum(np.floor(rel[ok]).astype(np.int64), self.n_cells - 1)
        return cells, ok

    def find_leaves(self, cells: np.ndarray) -> np.ndarray:
        """Index of the leaf containing each minimum cell (cells must lie in the root cube)."""
        q = morton_encode(cells)
        return np.searchsorted(self.codes, q, side="right") - 1

    def leaf_index_of_points(self, points) -> np.ndarray:
        """Leaf index per point, -1 outside the target volume."""
        cells, ok = self.point_cells(points)
        out = np.full(ok.shape, -1, np.int64)
        if ok.any():
            out[ok] = self.find_leaves(cells[ok])
        return out

    def exact_leaf(self, codes: np.ndarray) -> np.ndarray:
        """Index of the minimum-size leaf with each code, -1 where no such leaf exists."""
        pos = np.searchsorted(self.codes, codes)
        pos_c = np.minimum(pos, self.n_leaves - 1)
        hit = (self.codes[pos_c] == codes) & (self.levels[pos_c] == self.depth)
        return np.where(hit, pos_c, -1)

    def cell_range(self, box_min, box_max) -> tuple[np.ndarray, np.ndarray]:
        """Inclusive minimum-cell range of a metric box, clipped to the volume."""
        lo = np.floor((np.asarray(box_min) - self.volume_min) / self.min_node_size)
        hi = np.floor((np.asarray(box_max) - self.volume_min) / self.min_node_size)
        lo = np.maximum(lo.astype(np.int64), 0)
        hi = np.minimum(hi.astype(np.int64), self.n_cells - 1)
        return lo, hi

    def overlapping(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Mask of leaves overlapping an inclusive minimum-cell range."""
        mask = np.zeros(self.n_leaves, bool)
        mask[self.overlapping_indices(lo, hi)] = True
        return mask

    def overlapping_indices(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Sorted indices of the leaves overlapping an inclusive minimum-cell range.

        Morton codes are monotone in every coordinate, so the leaves meeting a box whose corners
        have codes m_lo <= m_hi are among the table rows holding m_lo ... m_hi. One such row range
        for the whole box can cover most of the table (a box straddling a coarse node boundary),
        so the box is cut at the boundaries of nodes `_RANGE_LEVELS` above the leaves' finest
        common level and each piece contributes its own row range; the exact overlap test then
        runs on those rows only.
        """
        lo = np.asarray(lo, np.int64)
        hi = np.asarray(hi, np.int64)
        if np.any(hi < lo):
            return np.zeros(0, np.int64)
        if kernels_on():
            return KERNELS["overlap_rows"](self.codes, self.ijk, self.levels, lo, hi,
                                            self.depth, _RANGE_LEVELS)
        extent = int(np.max(hi - lo)) + 1
        shift = max(0, extent.bit_length() - 1 - _RANGE_LEVELS)  # piece node: 2**shift cells
        n_lo, n_hi = lo >> shift, hi >> shift
        grids = np.meshgrid(*[np.arange(a, b + 1) for a, b in zip(n_lo, n_hi, strict=True)],
                            indexing="ij")
        nodes = np.stack([g.ravel() for g in grids], axis=1)
        p_lo = np.maximum(nodes << shift, lo)
        p_hi = np.minimum(((nodes + 1) << shift) - 1, hi)
        ends = np.searchsorted(self.codes, morton_encode(np.concatenate([p_lo, p_hi])), "right")
        first, last = ends[: len(nodes)] - 1, ends[len(nodes):]  # rows [first, last)
        order = np.argsort(first, kind="stable")
        first, last = first[order], np.maximum.accumulate(last[order])
        first = np.maximum(first, np.concatenate([[0], last[:-1]]))  # drop overlaps
        lengths = np.maximum(last - first, 0)
        rows = np.repeat(first - np.cumsum(np.concatenate([[0], lengths[:-1]])), lengths)
        rows += np.arange(rows.size)
        ijk = self.ijk[rows].astype(np.int64)
        span = self.spans(self.levels[rows])
        hit = np.all((ijk <= hi) & (ijk + span[:, None] - 1 >= lo), axis=1)
        return rows[hit]

    # ---- the sweep -------------------------------------------------------------------------
    def sweep(
        self, classify: Classifier, box_min: np.ndarray, box_max: np.ndarray,
        compiled: tuple | None = None, premerge: bool = False,
    ) -> tuple[np.ndarray, int]:
        """Refine leaves straddling a solid's surface, set leaves inside it EMPTY (Alg. 1 l.2).

        Only non-EMPTY leaves overlapping [box_min, box_max] (the solid's bounding box) are
        visited. Returns the indices (after the update) of the minimum-size leaves the surface
        passes through and which are not inside the solid, and the number of minimum cells
        newly set EMPTY. `compiled` = (kinds, table, scale) from
        `finger_geometry.compiled_links`, the same solid as `classify`: with numba the whole
        descent then runs compiled (same visiting order, same decisions); whenever a distance
        lies within rounding slack of a threshold it falls back to `classify`. `premerge`
        (compiled path, for a `merge` right after): merge back refinement inside the split
        leaves already while splicing; the boundary cells returned are then incomplete.
        """
        lo, hi = self.cell_range(box_min, box_max)
        self.touched = np.zeros(0, np.int64)  # leaves visited by the last sweep (for merge)
        if np.any(hi < lo):
            return np.zeros(0, np.int64), 0
        rows = self.overlapping_indices(lo, hi)
        src = src0 = rows[self.states[rows] != EMPTY]
        if compiled is not None and kernels_on() and src.size:
            done = self._sweep_compiled(compiled, src, lo, hi, premerge)
            if done is not None:
                return done
        c_ijk, c_lev, c_st = self.ijk[src].astype(np.int64), self.levels[src], self.states[src]
        removed = np.zeros(self.n_leaves, bool)
        new_parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        boundary_orig: list[np.ndarray] = []
        boundary_new_ijk: list[np.ndarray] = []
        emptied = 0
        any_split = False
        nd = 1 << self.dims
        while c_ijk.shape[0]:
            centres, half = self.geometry(c_ijk, c_lev)
            inside, touches = classify(centres, half)
            at_min = c_lev == self.depth
            split = touches & ~inside & ~at_min
            bnd = touches & ~inside & at_min
            emptied += int(np.sum(self.spans(c_lev[inside]) ** self.dims))
            c_st = c_st.copy()
            c_st[inside] = EMPTY
            if src is not None:  # first pass: rows of the existing table
                self.states[src] = c_st
                removed[src[split]] = True
                boundary_orig.append(src[bnd])
            else:
                keep = ~split
                new_parts.append((c_ijk[keep], c_lev[keep], c_st[keep]))
                boundary_new_ijk.append(c_ijk[bnd])
            any_split |= bool(split.any())
            # children of split cells become the next candidates; outside-volume ones are kept
            p_ijk, p_lev, p_st = c_ijk[split], c_lev[split], c_st[split]
            child_span = self.spans(p_lev + 1)
            ch_ijk = (
                p_ijk[:, None, :] + self._offsets[None, :, :] * child_span[:, None, None]
            ).reshape(-1, self.dims)
            ch_lev = np.repeat(p_lev + 1, nd).astype(np.uint8)
            ch_st = np.repeat(p_st, nd)
            ch_span = np.repeat(child_span, nd)
            visit = np.all((ch_ijk <= hi) & (ch_ijk + ch_span[:, None] - 1 >= lo), axis=1)
            new_parts.append((ch_ijk[~visit], ch_lev[~visit], ch_st[~visit]))
            c_ijk, c_lev, c_st, src = ch_ijk[visit], ch_lev[visit], ch_st[visit], None
        bnd_orig = np.concatenate(boundary_orig) if boundary_orig else np.zeros(0, np.int64)
        if not any_split:
            self.touched = src0
            return bnd_orig, emptied
        bnd_ijk = [self.ijk[bnd_orig].astype(np.int64), *boundary_new_ijk]
        n_ijk = np.concatenate([p[0] for p in new_parts])
        n_lev = np.concatenate([p[1] for p in new_parts])
        n_st = np.concatenate([p[2] for p in new_parts])
        n_codes = morton_encode(n_ijk)
        order = np.argsort(n_codes)
        was_touched = np.zeros(self.n_leaves, bool)
        was_touched[src0] = True
        self._splice(~removed, n_codes[order], n_ijk[order], n_lev[order], n_st[order],
                     was_touched)
        bnd = self.exact_leaf(morton_encode(np.concatenate(bnd_ijk)))
        return bnd[bnd >= 0], emptied

    def _sweep_compiled(self, compiled, src, lo, hi, premerge=False
                        ) -> tuple[np.ndarray, int] | None:
        """`sweep` with the compiled descent (tree_kernels); None (nothing changed) if unsure."""
        kinds, table, scale = compiled
        slack = KERNELS["slack_eps"] * max(scale, 1.0 + self._root_extent)
        out = KERNELS["descend"](
            self.ijk[src].astype(np.int64), self.levels[src], self.states[src], lo, hi,
            self.depth, self.volume_min, self.min_node_size, kinds, table, slack, self._offsets,
            premerge)
        ok, emptied, st0, split0, bnd0, n_ijk, n_lev, n_st, n_new, b_ijk, n_bnd = out
        if not ok:
            return None
        self.states[src] = st0
        if not split0.any():
            self.touched = src
            return src[bnd0], int(emptied)
        n = self.n_leaves
        total = n + int(n_new) - int(np.count_nonzero(split0))
        buf = self._reserve(total)
        base, total, self.touched, bnd = KERNELS["finish"](
            *buf, self._base, n, src, split0, bnd0, n_ijk, n_lev, n_st, n_new, b_ijk, n_bnd,
            self.depth, premerge)
        self._set_rows(base, total)
        return bnd, int(emptied)

    def _splice(self, keep, n_codes, n_ijk, n_lev, n_st, was_touched) -> None:
        """Drop rows not in `keep`, merge in new rows (sorted codes); set `touched` to the kept
        rows flagged in `was_touched` plus every new row. New codes never equal a kept code
        (they are children of removed rows), so position = insertion point + rank."""
        if kernels_on():
            self.codes, self.levels, self.states, self.ijk, self.touched = KERNELS["splice"](
                self.codes, self.levels, self.states, self.ijk, keep, was_touched, n_codes,
                n_lev.astype(np.uint8), n_st.astype(np.uint8), n_ijk.astype(self.ijk.dtype))
            return
        k_codes = self.codes[keep]
        at = np.searchsorted(k_codes, n_codes)
        self.codes = np.insert(k_codes, at, n_codes)
        self.levels = np.insert(self.levels[keep], at, n_lev.astype(np.uint8))
        self.states = np.insert(self.states[keep], at, n_st.astype(np.uint8))
        self.ijk = np.insert(self.ijk[keep], at, n_ijk.astype(self.ijk.dtype), axis=0)
        self.touched = np.flatnonzero(np.insert(was_touched[keep], at, True))

    def _set_table(self, ijk: np.ndarray, levels: np.ndarray, states: np.ndarray) -> None:
        codes = morton_encode(ijk)
        order = np.argsort(codes, kind="stable")
        self.codes = codes[order]
        self.levels = levels[order].astype(np.uint8)
        self.states = states[order].astype(np.uint8)
        self.ijk = ijk[order].astype(self.ijk.dtype)

    # ---- merge back ------------------------------------------------------------------------
    def merge(self, candidates: np.ndarray | None = None) -> int:
        """Replace full sibling groups whose leaves all share an UNEXPLORED/EMPTY state by
        their parent, cascading upward. `candidates` are leaf indices that changed (None = all).
        POSSIBLE_CONTACT/CONTACT leaves never merge: contact sets are sets of minimum cells.
        Returns the number of leaves removed."""
        nd = 1 << self.dims
        before = self.n_leaves
        if candidates is None:
            cand_codes, cand_lev = self.codes, self.levels
        else:
            cand_codes, cand_lev = self.codes[candidates], self.levels[candidates]
        cand_mask = cand_lev > 0
        cand_codes, cand_lev = cand_codes[cand_mask], cand_lev[cand_mask].astype(np.int64)
        if kernels_on():
            dead = KERNELS["merge"](self.codes, self.levels, self.states, cand_codes, cand_lev,
                                     self.depth, self.dims)
            cand_lev = cand_lev[:0]  # done: skip the numpy loop below
        else:
            dead = np.zeros(self.n_leaves, bool)
        for level in range(self.depth, 0, -1):
            if not cand_lev.size:
                break
            at = cand_lev == level
            if not at.any():
                continue
            shift = np.uint64(self.dims * (self.depth - level + 1))
            parents = np.unique(cand_codes[at] >> shift)
            child_step = np.uint64(1) << np.uint64(self.dims * (self.depth - level))
            first = parents << shift
            child_codes = (first[:, None] + np.arange(nd, dtype=np.uint64)[None, :] * child_step)
            pos = np.searchsorted(self.codes, child_codes.ravel())
            pos = np.minimum(pos, self.n_leaves - 1).reshape(-1, nd)
            ok = np.all(self.codes[pos] == child_codes, axis=1)
            ok &= np.all(self.levels[pos] == level, axis=1)
            st = self.states[pos]
            ok &= np.all(st == st[:, :1], axis=1) & (st[:, 0] <= EMPTY)
            if not ok.any():
                continue
            merged = pos[ok]
            self.levels[merged[:, 0]] = level - 1
            # dropped children keep their codes until the final compaction: the lookups of
            # higher levels only probe first-child codes, which never belong to a dropped leaf
            dead[merged[:, 1:].ravel()] = True
            self.levels[merged[:, 1:].ravel()] = 255
            cand_codes = np.concatenate([cand_codes[~at], first[ok]])
            cand_lev = np.concatenate([cand_lev[~at], np.full(int(ok.sum()), level - 1)])
        if kernels_on():
            if dead.size:
                buf = self._reserve(self.n_leaves)
                self._set_rows(*KERNELS["compact"](*buf, self._base, self.n_leaves, dead))
        elif dead.any():
            keep = ~dead
            self.codes, self.levels = self.codes[keep], self.levels[keep]
            self.states, self.ijk = self.states[keep], self.ijk[keep]
        return before - self.n_leaves


def validate_volume(dims, volume_min, volume_max, min_node_size):
    """Check a target volume and resolution; return (dims, vmin, vmax, size, depth) or raise."""
    if dims not in (2, 3):
        raise MapError(f"dims must be 2 or 3, got {dims!r}")
    try:
        vmin = np.asarray(volume_min, float).reshape(-1)
        vmax = np.asarray(volume_max, float).reshape(-1)
        size = float(min_node_size)
    except (TypeError, ValueError) as exc:
        raise MapError(f"volume/resolution not numeric: {exc}") from exc
    if vmin.shape != (dims,) or vmax.shape != (dims,):
        raise MapError(f"volume corners must have {dims} coordinates, got {vmin} / {vmax}")
    if not (np.all(np.isfinite(vmin)) and np.all(np.isfinite(vmax)) and np.isfinite(size)):
        raise MapError("volume corners and min_node_size must be finite (no NaN/inf)")
    if size <= 0.0:
        raise MapError(f"min_node_size must be > 0, got {size}")
    if size < MIN_NODE_SIZE_M[dims]:
        raise MapError(f"min_node_size {size} m is finer than {MIN_NODE_SIZE_M[dims]} m, the "
                       f"finest a {dims}D map takes (each update's cost grows without bound)")
    extent = vmax - vmin
    if np.any(extent <= 0.0):
        raise MapError(f"volume must have positive extent on every axis, got {extent}")
    cells = float(np.max(extent)) / size
    depth = max(0, int(np.ceil(np.log2(max(cells, 1.0)) - 1e-9)))
    if depth > MAX_DEPTH[dims]:
        raise MapError(f"volume/min_node_size = {cells:.3g} needs depth {depth} > "
                       f"{MAX_DEPTH[dims]} for dims={dims}")
    return dims, vmin, vmax, size, depth
