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

UNEXPLORED = 0
EMPTY = 1
POSSIBLE_CONTACT = 2
CONTACT = 3
STATE_NAMES = ("UNEXPLORED", "EMPTY", "POSSIBLE_CONTACT", "CONTACT")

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

    def _reserve(self, rows: int) -> tuple:
        """Buffers with room for `rows` rows whose first n_leaves rows are the table.

        The compiled updates edit the table in place (splice, compaction) instead of copying
        it; the table attributes are views of these buffers. Whoever assigns new arrays to the
        attributes (loading, the numpy path) simply makes the buffers stale: they are rebuilt
        from the current arrays on the next call."""
        current = (self.codes, self.levels, self.states, self.ijk)
        stale = self._buf is None or any(a is not b for a, b in zip(current, self._views,
                                                                     strict=False))
        if stale or self._buf[0].shape[0] < rows:
            n = self.n_leaves
            cap = rows + rows // 8 + 256  # room for a few updates without reallocating
            buf = (np.empty(cap, np.uint64), np.empty(cap, np.uint8), np.empty(cap, np.uint8),
                   np.empty((cap, self.dims), self.ijk.dtype))
            for b, a in zip(buf, current, strict=True):
                b[:n] = a
            self._buf = buf
            self._set_rows(n)
        return self._buf

    def _set_rows(self, n: int) -> None:
        """Make the table the first n rows of the buffers."""
        b = self._buf
        self.codes, self.levels, self.states, self.ijk = b[0][:n], b[1][:n], b[2][:n], b[3][:n]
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
        if _kernels_on():
            return _kernels["overlap_rows"](self.codes, self.ijk, self.levels, lo, hi,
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
        if compiled is not None and _kernels_on() and src.size:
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
        """`sweep` with the descent in `_descend_kernel`; None (nothing changed) if unsure."""
        kinds, table, scale = compiled
        ext = float(np.max(np.abs(np.concatenate([self.volume_min, self.volume_min
                                                  + self.root_size]))))
        slack = _kernels["slack_eps"] * max(scale, 1.0 + ext)
        out = _kernels["descend"](
            self.ijk[src].astype(np.int64), self.levels[src], self.states[src], lo, hi,
            self.depth, self.volume_min, self.min_node_size, kinds, table, slack, self._offsets)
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
        total, self.touched, bnd = _kernels["finish"](
            *buf, n, src, split0, bnd0, n_ijk, n_lev, n_st, n_new, b_ijk, n_bnd, self.depth,
            premerge)
        self._set_rows(total)
        return bnd, int(emptied)

    def _splice(self, keep, n_codes, n_ijk, n_lev, n_st, was_touched) -> None:
        """Drop rows not in `keep`, merge in new rows (sorted codes); set `touched` to the kept
        rows flagged in `was_touched` plus every new row. New codes never equal a kept code
        (they are children of removed rows), so position = insertion point + rank."""
        if _kernels_on():
            self.codes, self.levels, self.states, self.ijk, self.touched = _kernels["splice"](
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
        if _kernels_on():
            dead = _kernels["merge"](self.codes, self.levels, self.states, cand_codes, cand_lev,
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
        if _kernels_on():
            if dead.size:
                self._reserve(self.n_leaves)
                self._set_rows(_kernels["compact"](self.codes, self.levels, self.states,
                                                   self.ijk, dead))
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


# ---- compiled kernels (numba, optional) ----------------------------------------------------
def _grow(a: np.ndarray, n: int) -> np.ndarray:  # pragma: no cover - compiled
    if n < a.shape[0]:
        return a
    out = np.empty((2 * a.shape[0] + 16,) + a.shape[1:], a.dtype)  # noqa: RUF005 (numba)
    out[: a.shape[0]] = a
    return out


def _descend_kernel(f_ijk, f_lev, f_st, lo, hi, depth, vmin, size, kinds, table, slack,
                    offsets):  # pragma: no cover - compiled
    """The level-by-level loop of `SpatialTree.sweep` for one solid, in the same order.

    Returns (ok, emptied, first-pass states/split/boundary flags, new rows (ijk, level, state,
    count), boundary cells among new rows (ijk, count)); ok = False when some cell was unsure.
    """
    n0, dims = f_ijk.shape
    nd = 1 << dims
    st0 = f_st.copy()
    split0 = np.zeros(n0, np.bool_)
    bnd0 = np.zeros(n0, np.bool_)
    n_ijk = np.empty((max(16, 4 * n0), dims), np.int64)
    n_lev = np.empty(n_ijk.shape[0], np.uint8)
    n_st = np.empty(n_ijk.shape[0], np.uint8)
    b_ijk = np.empty((64, dims), np.int64)
    n_new = 0
    n_bnd = 0
    emptied = 0
    cur_ijk, cur_lev, cur_st = f_ijk, f_lev, f_st
    first = True
    while cur_ijk.shape[0] > 0:
        n_split = 0
        split = np.zeros(cur_ijk.shape[0], np.bool_)
        for i in range(cur_ijk.shape[0]):
            span = 1 << (depth - int(cur_lev[i]))
            fspan = float(span)
            half = 0.5 * fspan * size
            x0 = vmin[0] + (float(cur_ijk[i, 0]) + 0.5 * fspan) * size
            x1 = vmin[1] + (float(cur_ijk[i, 1]) + 0.5 * fspan) * size
            x2 = vmin[2] + (float(cur_ijk[i, 2]) + 0.5 * fspan) * size if dims == 3 else 0.0
            ins, tch, uns = _classify_one(kinds, table, dims, x0, x1, x2, half, slack)
            if uns:
                return (False, 0, st0, split0, bnd0, n_ijk, n_lev, n_st, 0, b_ijk, 0)
            st = cur_st[i]
            if ins:
                st = EMPTY
                emptied += span ** dims
            at_min = int(cur_lev[i]) == depth
            sp = tch and not ins and not at_min
            bnd = tch and not ins and at_min
            split[i] = sp
            n_split += sp
            if first:
                st0[i] = st
                split0[i] = sp
                bnd0[i] = bnd
            else:
                if not sp:
                    n_ijk = _grow(n_ijk, n_new)
                    n_lev = _grow(n_lev, n_new)
                    n_st = _grow(n_st, n_new)
                    for a in range(dims):
                        n_ijk[n_new, a] = cur_ijk[i, a]
                    n_lev[n_new] = cur_lev[i]
                    n_st[n_new] = st
                    n_new += 1
                if bnd:
                    b_ijk = _grow(b_ijk, n_bnd)
                    for a in range(dims):
                        b_ijk[n_bnd, a] = cur_ijk[i, a]
                    n_bnd += 1
        nxt_ijk = np.empty((n_split * nd, dims), np.int64)
        nxt_lev = np.empty(n_split * nd, np.uint8)
        nxt_st = np.empty(n_split * nd, np.uint8)
        n_nxt = 0
        for i in range(cur_ijk.shape[0]):
            if not split[i]:
                continue
            cs = 1 << (depth - int(cur_lev[i]) - 1)
            st = st0[i] if first else cur_st[i]
            for k in range(nd):
                visit = True
                for a in range(dims):
                    c = cur_ijk[i, a] + offsets[k, a] * cs
                    if c > hi[a] or c + cs - 1 < lo[a]:
                        visit = False
                if visit:
                    for a in range(dims):
                        nxt_ijk[n_nxt, a] = cur_ijk[i, a] + offsets[k, a] * cs
                    nxt_lev[n_nxt] = cur_lev[i] + 1
                    nxt_st[n_nxt] = st
                    n_nxt += 1
                else:
                    n_ijk = _grow(n_ijk, n_new)
                    n_lev = _grow(n_lev, n_new)
                    n_st = _grow(n_st, n_new)
                    for a in range(dims):
                        n_ijk[n_new, a] = cur_ijk[i, a] + offsets[k, a] * cs
                    n_lev[n_new] = cur_lev[i] + 1
                    n_st[n_new] = st
                    n_new += 1
        cur_ijk, cur_lev, cur_st = nxt_ijk[:n_nxt], nxt_lev[:n_nxt], nxt_st[:n_nxt]
        first = False
    return (True, emptied, st0, split0, bnd0, n_ijk, n_lev, n_st, n_new, b_ijk, n_bnd)


def _spread_one(x, dims):  # pragma: no cover - compiled
    """_part1by1 / _part1by2 of one value."""
    x = np.uint64(x)
    if dims == 2:
        x &= np.uint64(0xFFFFFFFF)
        x = (x | (x << np.uint64(16))) & np.uint64(0x0000FFFF0000FFFF)
        x = (x | (x << np.uint64(8))) & np.uint64(0x00FF00FF00FF00FF)
        x = (x | (x << np.uint64(4))) & np.uint64(0x0F0F0F0F0F0F0F0F)
        x = (x | (x << np.uint64(2))) & np.uint64(0x3333333333333333)
        return (x | (x << np.uint64(1))) & np.uint64(0x5555555555555555)
    x &= np.uint64(0x1FFFFF)
    x = (x | (x << np.uint64(32))) & np.uint64(0x1F00000000FFFF)
    x = (x | (x << np.uint64(16))) & np.uint64(0x1F0000FF0000FF)
    x = (x | (x << np.uint64(8))) & np.uint64(0x100F00F00F00F00F)
    x = (x | (x << np.uint64(4))) & np.uint64(0x10C30C30C30C30C3)
    return (x | (x << np.uint64(2))) & np.uint64(0x1249249249249249)


def _morton_one(ijk, row, dims):  # pragma: no cover - compiled
    """Morton code of one cell (row of an [n, dims] integer array); same bits as morton_encode."""
    code = np.uint64(0)
    for a in range(dims):
        code |= _spread_one(ijk[row, a], dims) << np.uint64(a)
    return code


def _argsort_runs(keys):  # pragma: no cover - compiled
    """Stable argsort of keys made of a few ascending runs (the descent emits new rows level by
    level, each batch already in Morton order): natural merge sort, O(n log runs)."""
    n = keys.shape[0]
    idx = np.arange(n)
    tmp = np.empty(n, np.int64)
    bounds = [0]
    for i in range(1, n):
        if keys[i] < keys[i - 1]:
            bounds.append(i)
    bounds.append(n)
    while len(bounds) > 2:
        nb = [0]
        for r in range(0, len(bounds) - 1, 2):
            a0, a1 = bounds[r], bounds[r + 1]
            if r + 2 >= len(bounds):  # odd run out: carry over
                tmp[a0:a1] = idx[a0:a1]
                nb.append(a1)
                continue
            b1 = bounds[r + 2]
            i, j, o = a0, a1, a0
            while i < a1 and j < b1:
                if keys[idx[j]] < keys[idx[i]]:
                    tmp[o] = idx[j]
                    j += 1
                else:
                    tmp[o] = idx[i]
                    i += 1
                o += 1
            tmp[o:o + a1 - i] = idx[i:a1]
            o += a1 - i
            tmp[o:o + b1 - j] = idx[j:b1]
            nb.append(b1)
        idx, tmp = tmp, idx
        bounds = nb
    return idx


def _bisect(a, lo, hi, v):  # pragma: no cover - compiled
    """First index in [lo, hi) of sorted `a` with a[index] >= v (hi if none)."""
    while lo < hi:
        mid = (lo + hi) >> 1
        if a[mid] < v:
            lo = mid + 1
        else:
            hi = mid
    return lo


def _move_rows(codes, levels, states, ijk, dst, i0, i1):  # pragma: no cover - compiled
    """Rows [i0, i1) to row dst, in place (the ranges may overlap; no temporary copy)."""
    if dst < i0:
        for i in range(i0, i1):
            _move_row(codes, levels, states, ijk, dst + i - i0, i)
    elif dst > i0:
        for i in range(i1 - 1, i0 - 1, -1):
            _move_row(codes, levels, states, ijk, dst + i - i0, i)


def _move_row(codes, levels, states, ijk, dst, src):  # pragma: no cover - compiled
    codes[dst], levels[dst], states[dst] = codes[src], levels[src], states[src]
    for a in range(ijk.shape[1]):
        ijk[dst, a] = ijk[src, a]


def _finish_kernel(codes, levels, states, ijk, n, src, split0, bnd0, n_ijk, n_lev, n_st, n_new,
                   b_ijk, n_bnd, depth, premerge):  # pragma: no cover - compiled
    """The sweep's bookkeeping after a compiled descent, in place: the first n rows of the
    buffers are the table, which has room for the result. Each split row is replaced by its
    new descendant leaves, which fill exactly its Morton range, so one backward pass moves the
    rows after each split row up by the growth so far and writes the sorted descendants in the
    gap (rows before the first split row do not move).

    `premerge`: first merge full sibling groups among each split row's descendants (at most
    back up to the split row itself), as `SpatialTree.merge` would right after this sweep —
    most of the refinement of an update without contact merges back, so this saves writing
    and re-reading it; the merge over the touched rows then does the rest (same result: merging
    converges to one fixpoint). Only for updates without contact: merged away boundary cells
    are then not needed.

    Returns (rows in the table, touched rows: kept rows of `src` and every new row ascending,
    boundary cells: first the old rows flagged in `bnd0` in `src` order, then `b_ijk` in
    emission order)."""
    dims = ijk.shape[1]
    nd = 1 << dims
    nc = np.empty(n_new, np.uint64)
    for j in range(n_new):
        nc[j] = _morton_one(n_ijk, j, dims)
    order = _argsort_runs(nc)
    m = 0
    for s_i in range(src.shape[0]):
        m += split0[s_i]
    rows = np.empty(m, np.int64)  # split rows, ascending
    cnt = np.empty(m, np.int64)  # new rows replacing each
    o_code = np.empty(n_new, np.uint64)  # the new rows, sorted (and pre-merged)
    o_lev = np.empty(n_new, np.uint8)
    o_st = np.empty(n_new, np.uint8)
    o_row = np.empty(n_new, np.int64)  # row of n_ijk holding the min corner
    n_out = 0
    k = 0
    j = 0
    for s_i in range(src.shape[0]):
        if not split0[s_i]:
            continue
        r = src[s_i]
        end = codes[r] + (np.uint64(1) << np.uint64(dims * (depth - int(levels[r]))))
        start = n_out
        while j < n_new and nc[order[j]] < end:
            jj = order[j]
            o_code[n_out], o_lev[n_out], o_st[n_out], o_row[n_out] = (
                nc[jj], n_lev[jj], n_st[jj], jj)
            n_out += 1
            j += 1
            while premerge and n_out - start >= nd:  # the stack top a full sibling group?
                g = n_out - nd
                lev = int(o_lev[g])
                if lev <= int(levels[r]) or o_st[g] > EMPTY:
                    break
                step = np.uint64(1) << np.uint64(dims * (depth - lev))
                if o_code[g] % (step << np.uint64(dims)) != 0:
                    break
                ok = True
                for q in range(1, nd):
                    if (o_lev[g + q] != lev or o_st[g + q] != o_st[g]
                            or o_code[g + q] != o_code[g] + np.uint64(q) * step):
                        ok = False
                        break
                if not ok:
                    break
                o_lev[g] = lev - 1
                n_out = g + 1
        rows[k], cnt[k] = r, n_out - start
        k += 1
    total = n + n_out - m
    shift = total - n
    hi_old = n
    jn = n_out
    for k in range(m - 1, -1, -1):
        r = rows[k]
        _move_rows(codes, levels, states, ijk, r + 1 + shift, r + 1, hi_old)
        shift -= cnt[k] - 1
        at = r + shift
        for q in range(cnt[k]):
            jj = jn - cnt[k] + q
            codes[at + q], levels[at + q], states[at + q] = o_code[jj], o_lev[jj], o_st[jj]
            for a in range(dims):
                ijk[at + q, a] = n_ijk[o_row[jj], a]
        jn -= cnt[k]
        hi_old = r
    n_new = n_out
    touched = np.empty(src.shape[0] - m + n_new, np.int64)
    bnd = np.empty(n_bnd + src.shape[0], np.int64)
    n_t = 0
    n_b = 0
    k = 0
    grown = 0  # rows added before the current old row
    for s_i in range(src.shape[0]):
        r = src[s_i]
        while k < m and rows[k] < r:
            grown += cnt[k] - 1
            k += 1
        if split0[s_i]:
            for q in range(cnt[k]):
                touched[n_t] = r + grown + q
                n_t += 1
        else:
            touched[n_t] = r + grown
            n_t += 1
            if bnd0[s_i]:
                bnd[n_b] = r + grown
                n_b += 1
    for q in range(n_bnd):
        c = _morton_one(b_ijk, q, dims)
        p = _bisect(codes, 0, total, c)
        if p < total and codes[p] == c and levels[p] == depth:
            bnd[n_b] = p
            n_b += 1
    return total, touched, bnd[:n_b]


def _splice_kernel(codes, levels, states, ijk, keep, was_touched, n_codes, n_lev, n_st, n_ijk
                   ):  # pragma: no cover - compiled
    """`SpatialTree._splice` as one linear merge of the kept rows with the new sorted rows."""
    n_keep = 0
    for i in range(codes.shape[0]):
        n_keep += keep[i]
    total = n_keep + n_codes.shape[0]
    o_codes = np.empty(total, codes.dtype)
    o_lev = np.empty(total, levels.dtype)
    o_st = np.empty(total, states.dtype)
    o_ijk = np.empty((total, ijk.shape[1]), ijk.dtype)
    touched = np.empty(total, np.int64)
    n_t = 0
    i = 0
    j = 0
    for o in range(total):
        while i < codes.shape[0] and not keep[i]:
            i += 1
        if j < n_codes.shape[0] and (i >= codes.shape[0] or n_codes[j] < codes[i]):
            o_codes[o], o_lev[o], o_st[o] = n_codes[j], n_lev[j], n_st[j]
            for a in range(ijk.shape[1]):
                o_ijk[o, a] = n_ijk[j, a]
            touched[n_t] = o
            n_t += 1
            j += 1
        else:
            o_codes[o], o_lev[o], o_st[o] = codes[i], levels[i], states[i]
            for a in range(ijk.shape[1]):
                o_ijk[o, a] = ijk[i, a]
            if was_touched[i]:
                touched[n_t] = o
                n_t += 1
            i += 1
    return o_codes, o_lev, o_st, o_ijk, touched[:n_t]


def _merge_kernel(codes, levels, states, cand_codes, cand_lev, depth, dims
                  ):  # pragma: no cover - compiled
    """`SpatialTree.merge` level by level, one parent group at a time (groups of one level are
    disjoint, so this equals the numpy version's all-at-once check). Edits `levels` in place
    (255 = dropped) and returns the dropped rows, ascending."""
    nd = 1 << dims
    n = codes.shape[0]
    dead = np.empty(64, np.int64)
    n_dead = 0
    cc = cand_codes.copy()
    cl = cand_lev.copy()
    m = cc.shape[0]
    pos = np.empty(nd, np.int64)
    for level in range(depth, 0, -1):
        shift = np.uint64(dims * (depth - level + 1))
        step = np.uint64(1) << np.uint64(dims * (depth - level))
        parents = np.empty(m, np.uint64)
        n_par = 0
        for i in range(m):
            if cl[i] == level:
                parents[n_par] = cc[i] >> shift
                n_par += 1
        if n_par == 0:
            continue
        parents = np.unique(parents[:n_par])
        merged = np.empty(parents.shape[0], np.uint64)
        n_m = 0
        for g in range(parents.shape[0]):
            first = parents[g] << shift
            ok = True
            for k in range(nd):
                child = first + np.uint64(k) * step
                p = pos[k - 1] + 1 if k else 0  # siblings usually follow each other
                if k == 0 or p >= n or codes[p] != child:
                    p = min(np.searchsorted(codes, child), n - 1)
                if codes[p] != child or levels[p] != level:
                    ok = False
                    break
                pos[k] = p
            if not ok:
                continue
            st = states[pos[0]]
            if st > EMPTY:
                continue
            for k in range(1, nd):
                if states[pos[k]] != st:
                    ok = False
                    break
            if not ok:
                continue
            levels[pos[0]] = level - 1
            for k in range(1, nd):
                dead = _grow(dead, n_dead)
                dead[n_dead] = pos[k]
                n_dead += 1
                levels[pos[k]] = 255
            merged[n_m] = first
            n_m += 1
        # candidates of this level are done; merged parents join the next level's
        keep_n = 0
        for i in range(m):
            if cl[i] != level:
                cc[keep_n] = cc[i]
                cl[keep_n] = cl[i]
                keep_n += 1
        if keep_n + n_m > cc.shape[0]:
            cc2 = np.empty(keep_n + n_m, np.uint64)
            cl2 = np.empty(keep_n + n_m, np.int64)
            cc2[:keep_n] = cc[:keep_n]
            cl2[:keep_n] = cl[:keep_n]
            cc, cl = cc2, cl2
        for g in range(n_m):
            cc[keep_n + g] = merged[g]
            cl[keep_n + g] = level - 1
        m = keep_n + n_m
    return np.sort(dead[:n_dead])


def _compact_kernel(codes, levels, states, ijk, dead):  # pragma: no cover - compiled
    """Drop the rows `dead` (ascending) in place, the merge's final compaction; returns the new
    row count. Rows before the first dead one stay where they are."""
    n = codes.shape[0]
    for k in range(dead.shape[0]):
        end = dead[k + 1] if k + 1 < dead.shape[0] else n
        _move_rows(codes, levels, states, ijk, dead[k] - k, dead[k] + 1, end)
    return n - dead.shape[0]


def _overlap_kernel(ijk, levels, first, last, lo, hi, depth):  # pragma: no cover - compiled
    """Rows in the disjoint sorted ranges [first, last) overlapping the cell box [lo, hi]."""
    n = 0
    for r in range(first.shape[0]):
        n += max(last[r] - first[r], 0)
    out = np.empty(n, np.int64)
    m = 0
    dims = ijk.shape[1]
    for r in range(first.shape[0]):
        for i in range(first[r], last[r]):
            span = 1 << (depth - int(levels[i]))
            hit = True
            for a in range(dims):
                c = int(ijk[i, a])
                if c > hi[a] or c + span - 1 < lo[a]:
                    hit = False
                    break
            if hit:
                out[m] = i
                m += 1
    return out[:m]


def _upper_bound(a, v):  # pragma: no cover - compiled
    """np.searchsorted(a, v, "right") for one value."""
    lo, hi = 0, a.shape[0]
    while lo < hi:
        mid = (lo + hi) >> 1
        if a[mid] <= v:
            lo = mid + 1
        else:
            hi = mid
    return lo


def _overlap_rows_kernel(codes, ijk, levels, lo, hi, depth, range_levels
                         ):  # pragma: no cover - compiled
    """`SpatialTree.overlapping_indices` in one call (same pieces, same rows)."""
    dims = ijk.shape[1]
    extent = 1
    for a in range(dims):
        extent = max(extent, hi[a] - lo[a] + 1)
    bits = 0
    while (1 << (bits + 1)) <= extent:
        bits += 1  # = extent.bit_length() - 1
    shift = max(0, bits - range_levels)
    n_lo = lo >> shift
    n_hi = hi >> shift
    count = 1
    for a in range(dims):
        count *= n_hi[a] - n_lo[a] + 1
    first = np.empty(count, np.int64)
    last = np.empty(count, np.int64)
    corner = np.empty((2, dims), np.int64)
    node = n_lo.copy()
    for q in range(count):  # pieces in meshgrid "ij" order (last axis fastest)
        for a in range(dims):
            corner[0, a] = max(node[a] << shift, lo[a])
            corner[1, a] = min(((node[a] + 1) << shift) - 1, hi[a])
        first[q] = _upper_bound(codes, _morton_one(corner, 0, dims)) - 1
        last[q] = _upper_bound(codes, _morton_one(corner, 1, dims))
        a = dims - 1
        while a >= 0:
            node[a] += 1
            if node[a] <= n_hi[a]:
                break
            node[a] = n_lo[a]
            a -= 1
    order = np.argsort(first, kind="mergesort")
    f2 = np.empty(count, np.int64)
    l2 = np.empty(count, np.int64)
    run = -(1 << 62)
    for q in range(count):
        prev = run
        run = max(run, last[order[q]])
        l2[q] = run
        f2[q] = max(first[order[q]], prev if q else 0)
    return _overlap_kernel(ijk, levels, f2, l2, lo, hi, depth)


def _load_kernels() -> dict | None:
    """Compile the kernels with numba if it is installed and the classifier kernel is."""
    from grasp_nodes.core.space_sweeper import finger_geometry as fg

    if not fg.HAVE_NUMBA:
        return None
    import numba

    global _splice_kernel, _classify_one, _morton_one, _spread_one
    global _argsort_runs, _bisect, _overlap_kernel, _upper_bound, _move_rows, _move_row
    _classify_one = fg._classify_one
    _spread_one = numba.njit(cache=True, inline="always")(_spread_one)
    _morton_one = numba.njit(cache=True, inline="always")(_morton_one)
    _argsort_runs = numba.njit(cache=True)(_argsort_runs)
    _move_row = numba.njit(cache=True, inline="always")(_move_row)
    _move_rows = numba.njit(cache=True, inline="always")(_move_rows)
    _bisect = numba.njit(cache=True, inline="always")(_bisect)
    jit = numba.njit(cache=True)
    _upper_bound = numba.njit(cache=True, inline="always")(_upper_bound)
    _overlap_kernel = jit(_overlap_kernel)
    _splice_kernel = jit(_splice_kernel)
    return {"finish": jit(_finish_kernel), "descend": jit(_descend_kernel),
            "splice": _splice_kernel,
            "merge": jit(_merge_kernel), "compact": jit(_compact_kernel),
            "overlap_rows": jit(_overlap_rows_kernel),
            "slack_eps": fg._SLACK_EPS}


_classify_one = None
_grow = _grow
try:
    import numba as _numba

    _grow = _numba.njit(cache=True, inline="always")(_grow)
except ImportError:  # pragma: no cover - depends on the environment
    pass
_kernels = _load_kernels()


def _kernels_on() -> bool:
    """Compiled kernels available and not switched off (finger_geometry.USE_NUMBA)."""
    from grasp_nodes.core.space_sweeper import finger_geometry as fg

    return _kernels is not None and fg.USE_NUMBA
