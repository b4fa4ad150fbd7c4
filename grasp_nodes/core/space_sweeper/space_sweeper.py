"""The Space-Sweeping algorithm (thesis §4.3.3, Algorithm 1) on an adaptive region tree.

A finger moving through the target volume carves out empty space (Fig. 4.2); on each contact
event the cells holding the contacting link's forward-facing surface become a possible-contact
set C; later sweeps drop from C whatever the finger passes through; C becomes CONTACT when its
span falls under `contact_extent_threshold` (40 mm in §4.3.4) — a contact location — or when
`finalize()` says all motions were tried — a bounding surface. The mapper sees only finger poses
computed from the hand's own state and a boolean contact signal (§4.3.2), never the object.

Sets keep narrowing after they are classified: a CONTACT cell the finger later passes through is
set EMPTY (the object cannot be where the finger has been), so no swept cell is ever CONTACT.

Narrowing below the cells: a cell the object pokes into is never swept whole, so by cells alone a
set cannot shrink past the cells along the object's faces near the contact (a block corner ended
as 4-7 cells). The contact lies on the forward surface of the event pose, though, so each set
also keeps points sampled on that surface (`forward_surface_points`, spacing
`SAMPLE_FRACTION` of a cell): a sample swept by at least its covering radius by a later pose
carries no possible contact any more, and a member cell is dropped once none of its set's live
samples reaches into it. A corner the pad rolls over thus ends as the cell(s) holding the corner
(§4.3.3: "sharp points can be narrowed to a single voxel"), while a face the pad lies on is never
swept and stays a bounding patch. Pose errors can make later poses sweep the true contact too
(the §4.3.4 tracker error): the samples swept least are then kept, never the whole set refuted
on sub-cell evidence alone.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.distance import pdist

from grasp_nodes.core.errors import MapError
from grasp_nodes.core.space_sweeper import finger_geometry
from grasp_nodes.core.space_sweeper.finger_geometry import (
    FingerPose,
    Link,
    classify_cells,
    compiled_links,
    covering_radius,
    forward_surface_points,
)
from grasp_nodes.core.space_sweeper.spatial_tree import (
    CONTACT,
    EMPTY,
    POSSIBLE_CONTACT,
    UNEXPLORED,
    SpatialTree,
    morton_encode,
    validate_volume,
)

OPEN = "open"  # possible-contact set still being narrowed (cells POSSIBLE_CONTACT)
LOCATED = "location"  # span < threshold: a contact location (Alg. 1 l.6)
BOUNDING = "bounding"  # closed by finalize(): a bounding surface (Alg. 1 l.7)
REFUTED = "refuted"  # every cell was swept: the finger passed through the whole set

ContactInfo = bool | Mapping[str, bool] | Sequence[str] | None
SAMPLE_FRACTION = {2: 1 / 8, 3: 1 / 4}  # forward-surface sample spacing per min cell edge


@dataclass
class ContactSet:
    """One contact event's set C of minimum-size cells."""

    id: int
    links: tuple[str, ...]
    created_update: int
    status: str = OPEN
    n_nodes: int = 0
    extent: float = 0.0  # span: diameter of the cell centres + one cell (m)
    centroid: np.ndarray | None = None


@dataclass(frozen=True)
class ContactLocation:
    id: int
    centroid: np.ndarray
    extent: float
    n_nodes: int
    kind: str  # LOCATED ("location") or BOUNDING ("bounding")
    links: tuple[str, ...]


@dataclass(frozen=True)
class UpdateResult:
    cells_emptied: int  # minimum cells newly set EMPTY
    new_set: int | None  # id of the contact set opened by this update
    classified: tuple[int, ...]  # sets that became contact locations in this update
    open_sets: int


def set_span(points: np.ndarray, cell: float) -> float:
    """Span of a set of cell centres: their diameter plus one cell edge (§4.3.4 "span")."""
    n = points.shape[0]
    if n == 0:
        return 0.0
    if n == 1:
        return cell
    if n <= 2000:
        return float(pdist(points).max()) + cell
    # many cells: widest projection over a fan of directions (under-estimates by < 0.1 %)
    dims = points.shape[1]
    if dims == 2:
        a = np.linspace(0.0, np.pi, 64, endpoint=False)
        dirs = np.stack([np.cos(a), np.sin(a)], axis=1)
    else:
        k = np.arange(400) + 0.5
        phi, z = np.pi * (1 + 5**0.5) * k, 1 - k / 400
        rho = np.sqrt(1 - z**2)
        dirs = np.stack([rho * np.cos(phi), rho * np.sin(phi), z], axis=1)
    proj = points @ dirs.T
    return float(np.max(proj.max(axis=0) - proj.min(axis=0))) + cell


class SpaceSweeper:
    """Space-sweeping mapper over a target volume (2D quadtree or 3D octree)."""

    def __init__(
        self,
        dims: int,
        volume_min,
        volume_max,
        min_node_size: float = 0.001,
        contact_extent_threshold: float = 0.040,
        merge: bool = True,
    ):
        thr = float(contact_extent_threshold)
        if not np.isfinite(thr) or thr <= 0.0:
            raise MapError(f"contact_extent_threshold must be finite and > 0, got {thr}")
        self.tree = SpatialTree(dims, volume_min, volume_max, min_node_size)
        self.contact_extent_threshold = thr
        self.merge_enabled = bool(merge)
        self._clear_sets()

    # ---- configuration ---------------------------------------------------------------------
    @property
    def dims(self) -> int:
        return self.tree.dims

    @property
    def min_node_size(self) -> float:
        return self.tree.min_node_size

    def _clear_sets(self) -> None:
        self._mem_ijk = np.zeros((0, self.dims), np.int64)  # members: minimum cells
        self._mem_set = np.zeros(0, np.int64)  # members: owning set id
        self._smp_pts = np.zeros((0, self.dims))  # live forward-surface samples (m)
        self._smp_set = np.zeros(0, np.int64)  # samples: owning set id
        self._sets: dict[int, ContactSet] = {}
        self._next_id = 0
        self.n_updates = 0

    def reset(self) -> None:
        """Forget everything: one UNEXPLORED root, no contact sets."""
        self.tree.clear()
        self._clear_sets()

    def set_volume(self, volume_min, volume_max, min_node_size: float | None = None) -> None:
        """New target volume (and resolution); clears the map. Bad input leaves it unchanged."""
        size = self.min_node_size if min_node_size is None else min_node_size
        validate_volume(self.dims, volume_min, volume_max, size)
        self.tree = SpatialTree(self.dims, volume_min, volume_max, size)
        self._clear_sets()

    # ---- Algorithm 1 -----------------------------------------------------------------------
    def update(self, finger: FingerPose | Sequence[Link], contact: ContactInfo = False
               ) -> UpdateResult:
        """One finger pose (from the hand's own kinematics) and its contact signal.

        `contact`: False/None = no contact; True = contact somewhere on the finger (every link's
        forward surface is a candidate); a mapping link name → bool or a sequence of link names
        = contact on those links only.
        """
        if not isinstance(finger, FingerPose):
            finger = FingerPose(tuple(finger))
        if not finger.links:
            raise MapError("finger has no links")
        finger.validate()
        if finger.dims != self.dims:
            raise MapError(f"finger is {finger.dims}D but the map is {self.dims}D")
        touching = self._contact_links(finger, contact)
        lo, hi = finger.aabb()
        tree = self.tree
        compiled = compiled_links(finger) if finger_geometry.USE_NUMBA else None
        _, emptied = tree.sweep(lambda c, h: classify_cells(finger, c, h), lo, hi, compiled,
                                premerge=self.merge_enabled and not touching)
        changed = self._prune_members(lo, hi)
        freed = self._prune_samples(finger, lo, hi, changed)
        new_id = self._open_set(finger, touching) if touching else None
        if new_id is not None:
            changed.add(new_id)
        classified = self._refresh(changed)
        if self.merge_enabled:
            tree.merge(np.concatenate([tree.touched, freed]) if freed.size else tree.touched)
        self.n_updates += 1
        n_open = sum(s.status == OPEN for s in self._sets.values())
        return UpdateResult(emptied, new_id, tuple(classified), n_open)

    def finalize(self) -> list[int]:
        """All appropriate motions were tried (Alg. 1 l.7): open sets become bounding surfaces."""
        closed = [s.id for s in self._sets.values() if s.status == OPEN and s.n_nodes > 0]
        for sid in closed:
            self._sets[sid].status = BOUNDING
            self._mark(sid, CONTACT)
        return closed

    def _contact_links(self, finger: FingerPose, contact: ContactInfo) -> list[Link]:
        if contact is None or contact is False:
            return []
        if contact is True:
            return list(finger.links)
        names = finger.names()
        if isinstance(contact, Mapping):
            wanted = [name for name, on in contact.items() if on]
        elif isinstance(contact, str):
            wanted = [contact]
        else:
            wanted = list(contact)
        unknown = [n for n in wanted if n not in names]
        if unknown:
            raise MapError(f"contact on unknown link(s) {unknown}; finger has {names}")
        return [link for link in finger.links if link.name in wanted]

    def _prune_members(self, lo, hi) -> set[int]:
        """Drop members the finger passed through (their leaf is now EMPTY) — Alg. 1 l.4."""
        if not self._mem_set.size:
            return set()
        cl, ch = self.tree.cell_range(lo, hi)
        near = np.flatnonzero(np.all((self._mem_ijk >= cl) & (self._mem_ijk <= ch), axis=1))
        if not near.size:
            return set()
        leaf = self.tree.exact_leaf(morton_encode(self._mem_ijk[near]))
        gone = near[(leaf < 0) | (self.tree.states[np.maximum(leaf, 0)] == EMPTY)]
        if not gone.size:
            return set()
        changed = {int(s) for s in np.unique(self._mem_set[gone])}
        keep = np.ones(self._mem_set.size, bool)
        keep[gone] = False
        self._mem_ijk, self._mem_set = self._mem_ijk[keep], self._mem_set[keep]
        return changed

    @property
    def sample_spacing(self) -> float:
        """Spacing of the forward-surface samples (m)."""
        return SAMPLE_FRACTION[self.dims] * self.min_node_size

    def _prune_samples(self, finger: FingerPose, lo, hi, changed: set[int]) -> np.ndarray:
        """Drop the samples this pose swept by their covering radius and the member cells no
        live sample of their set reaches into (Alg. 1 l.4 below the cells). Adds the sets that
        changed to `changed`; returns the leaves that became UNEXPLORED (merge candidates)."""
        if self._smp_set.size:
            rho = self._sample_radius()
            near = np.flatnonzero(np.all((self._smp_pts >= lo) & (self._smp_pts <= hi), axis=1))
            if near.size:
                depth = -finger.sdf(self._smp_pts[near])
                gone = depth >= rho * (1.0 + 1e-9)
                if gone.any():
                    self._keep_least_swept(near, depth, gone)
                    dead = near[gone]
                    changed |= {int(x) for x in np.unique(self._smp_set[dead])}
                    keep = np.ones(self._smp_set.size, bool)
                    keep[dead] = False
                    self._smp_pts, self._smp_set = self._smp_pts[keep], self._smp_set[keep]
        dropped = [self._drop_unreached(sid) for sid in sorted(changed)]
        if not dropped:
            return np.zeros(0, np.int64)
        return self._release(np.concatenate(dropped))

    def _keep_least_swept(self, near: np.ndarray, depth: np.ndarray, gone: np.ndarray) -> None:
        """A set whose every live sample this pose sweeps keeps the least swept ones: the
        object did touch the surface, so the poses disagree by more than the samples resolve
        (pose error); the contact is most likely where they were swept least."""
        sets = self._smp_set[near]
        for sid in np.unique(sets[gone]):
            mine = sets == sid
            if np.count_nonzero(mine & gone) < np.count_nonzero(self._smp_set == sid):
                continue
            least = depth[mine].min()
            gone[mine & (depth <= least + self._sample_radius())] = False

    def _sample_radius(self) -> float:
        return covering_radius(self.dims, self.sample_spacing)

    def _reached_cells(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Minimum cells [n, 2**dims, dims] each sample's covering ball may reach into (the ball
        is narrower than a cell, so at most two per axis) and a mask of real ones (in the
        volume; a duplicate of the first where the ball stays in one cell on an axis)."""
        tree = self.tree
        rho = self._sample_radius()
        rel = (pts - tree.volume_min) / self.min_node_size
        c_lo = np.floor(rel - rho / self.min_node_size).astype(np.int64)
        c_hi = np.floor(rel + rho / self.min_node_size).astype(np.int64)
        offs = tree._offsets  # [2**dims, dims] of 0/1
        cells = c_lo[:, None, :] + offs[None] * (c_hi - c_lo)[:, None, :]
        real = np.all((cells >= 0) & (cells < tree.n_cells), axis=2)
        return cells, real

    def _drop_unreached(self, sid: int) -> np.ndarray:
        """Remove members of set `sid` that none of its live samples reaches; their cells."""
        mine = np.flatnonzero(self._mem_set == sid)
        if not mine.size:
            return np.zeros((0, self.dims), np.int64)
        cells, real = self._reached_cells(self._smp_pts[self._smp_set == sid])
        reached = np.unique(morton_encode(cells[real]))
        lost = mine[~np.isin(morton_encode(self._mem_ijk[mine]), reached)]
        if not lost.size:
            return np.zeros((0, self.dims), np.int64)
        out = self._mem_ijk[lost]
        keep = np.ones(self._mem_set.size, bool)
        keep[lost] = False
        self._mem_ijk, self._mem_set = self._mem_ijk[keep], self._mem_set[keep]
        return out

    def _release(self, cells: np.ndarray) -> np.ndarray:
        """Give cells dropped from a set the state the remaining sets imply: CONTACT if a
        classified set still holds them, POSSIBLE_CONTACT if an open one does, else UNEXPLORED
        (nothing swept them whole). Returns the leaves that became UNEXPLORED."""
        tree = self.tree
        codes = np.unique(morton_encode(cells))
        leaf = tree.exact_leaf(codes)
        ok = leaf >= 0
        codes, leaf = codes[ok], leaf[ok]
        ok = tree.states[leaf] != EMPTY
        codes, leaf = codes[ok], leaf[ok]
        if not leaf.size:
            return np.zeros(0, np.int64)
        state = np.full(leaf.size, UNEXPLORED, np.uint8)
        held = morton_encode(self._mem_ijk)
        for st, wanted in ((POSSIBLE_CONTACT, (OPEN,)), (CONTACT, (LOCATED, BOUNDING))):
            ids = [s.id for s in self._sets.values() if s.status in wanted]
            by = held[np.isin(self._mem_set, ids)]
            state[np.isin(codes, by)] = st
        tree.states[leaf] = state
        return leaf[state == UNEXPLORED].astype(np.int64)

    def _open_set(self, finger: FingerPose, links: list[Link]) -> int | None:
        """Alg. 1 l.3: cells holding the contacting links' forward surface, minus known-empty
        space; the surface samples that narrow the set below its cells go with it."""
        tree = self.tree
        pts = np.concatenate([forward_surface_points(lk, self.sample_spacing)
                              for lk in links])
        pts = pts[-finger.sdf(pts) < self._sample_radius()]  # not inside another link
        cells, real = self._reached_cells(pts)
        leaf = np.full(real.shape, -1, np.int64)
        leaf[real] = tree.exact_leaf(morton_encode(cells[real]))
        real &= leaf >= 0
        real[real] = tree.states[leaf[real]] != EMPTY
        pts = pts[real.any(axis=1)]
        if not pts.shape[0]:
            return None
        leaves = np.unique(leaf[real])
        sid = self._next_id
        self._next_id += 1
        self._sets[sid] = ContactSet(sid, tuple(lk.name for lk in links), self.n_updates)
        st = tree.states[leaves]
        tree.states[leaves] = np.where(st == CONTACT, CONTACT, POSSIBLE_CONTACT)
        self._mem_ijk = np.concatenate([self._mem_ijk, tree.ijk[leaves].astype(np.int64)])
        self._mem_set = np.concatenate([self._mem_set, np.full(leaves.size, sid, np.int64)])
        self._smp_pts = np.concatenate([self._smp_pts, pts])
        self._smp_set = np.concatenate([self._smp_set, np.full(pts.shape[0], sid, np.int64)])
        return sid

    def _refresh_stats(self, changed: set[int]) -> None:
        for sid in changed:
            s = self._sets[sid]
            centres = self._member_centres(sid)
            s.n_nodes = int(centres.shape[0])
            s.extent = set_span(centres, self.min_node_size)
            s.centroid = centres.mean(axis=0) if s.n_nodes else None

    def _refresh(self, changed: set[int]) -> list[int]:
        """Recompute span/centroid of changed sets and apply Alg. 1 l.5-6."""
        classified = []
        self._refresh_stats(changed)
        for sid in sorted(changed):
            s = self._sets[sid]
            if s.n_nodes == 0:
                s.status = REFUTED
            elif s.status == OPEN and s.extent < self.contact_extent_threshold:
                s.status = LOCATED
                self._mark(sid, CONTACT)
                classified.append(sid)
        return classified

    def _member_centres(self, sid: int) -> np.ndarray:
        ijk = self._mem_ijk[self._mem_set == sid]
        return self.tree.volume_min + (ijk + 0.5) * self.min_node_size

    def _mark(self, sid: int, state: int) -> None:
        leaf = self.tree.exact_leaf(morton_encode(self._mem_ijk[self._mem_set == sid]))
        self.tree.states[leaf[leaf >= 0]] = state

    # ---- outputs ---------------------------------------------------------------------------
    def contact_sets(self) -> list[ContactSet]:
        return list(self._sets.values())

    def contact_locations(self) -> list[ContactLocation]:
        """Classified sets (contact locations and bounding surfaces): centroid + span."""
        return [
            ContactLocation(s.id, s.centroid, s.extent, s.n_nodes, s.status, s.links)
            for s in self._sets.values()
            if s.status in (LOCATED, BOUNDING) and s.n_nodes > 0
        ]

    def leaves(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Leaves overlapping the target volume: centres [n, dims] (m), edge lengths (m), states."""
        t = self.tree
        m = t.in_volume_mask()
        centres, half = t.geometry(t.ijk[m], t.levels[m])
        return centres, 2.0 * half, t.states[m].copy()

    def is_free(self, points) -> np.ndarray:
        """True where a point lies in space the finger has swept (EMPTY); False elsewhere or
        outside the target volume."""
        idx = self.tree.leaf_index_of_points(points)
        out = np.zeros(idx.shape, bool)
        ok = idx >= 0
        out[ok] = self.tree.states[idx[ok]] == EMPTY
        return out

    def state_at(self, points) -> np.ndarray:
        """Leaf state at each point (-1 outside the target volume)."""
        idx = self.tree.leaf_index_of_points(points)
        return np.where(idx >= 0, self.tree.states[np.maximum(idx, 0)].astype(int), -1)

    def free_leaves(self) -> tuple[np.ndarray, np.ndarray]:
        centres, sizes, states = self.leaves()
        return centres[states == EMPTY], sizes[states == EMPTY]

    def counts(self) -> np.ndarray:
        """Number of leaves per state [UNEXPLORED, EMPTY, POSSIBLE_CONTACT, CONTACT]."""
        return np.bincount(self.leaves()[2], minlength=4)[:4]

    def n_nodes(self) -> int:
        """All tree nodes (leaves + implicit inner nodes), the thesis' "nodes" (§4.3.4)."""
        return self.tree.n_leaves + self.tree.n_inner

    def memory_bytes(self) -> int:
        """Bytes held by the map: leaf table, contact-set membership, samples, set records."""
        per_set = 96  # ContactSet record incl. centroid, rough CPython size
        return int(self.tree.memory_bytes() + self._mem_ijk.nbytes + self._mem_set.nbytes
                   + self._smp_pts.nbytes + self._smp_set.nbytes + per_set * len(self._sets))


__all__ = [
    "BOUNDING", "CONTACT", "EMPTY", "LOCATED", "OPEN", "POSSIBLE_CONTACT", "REFUTED",
    "UNEXPLORED", "ContactLocation", "ContactSet", "SpaceSweeper", "UpdateResult", "set_span",
]
