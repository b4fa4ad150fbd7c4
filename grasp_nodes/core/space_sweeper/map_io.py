"""Save/load a space-sweeping map (npz), export contacts.csv and a PNG plot."""

from __future__ import annotations

import io
import os
import tempfile
import zlib
from pathlib import Path

import numpy as np

from grasp_nodes.core.errors import MapError
from grasp_nodes.core.space_sweeper.space_sweeper import ContactSet, SpaceSweeper
from grasp_nodes.core.space_sweeper.spatial_tree import CONTACT, STATE_NAMES, SpatialTree

FORMAT = "grasp_nodes.space_sweeper"
FORMAT_VERSION = 2  # 2: contact sets carry their forward-surface samples (smp_pts, smp_set)
_ARRAYS = ("codes", "levels", "states", "ijk", "mem_ijk", "mem_set", "smp_pts", "smp_set")
_SET_STATUS = ("open", "location", "bounding", "refuted")


def _checksum(arrays: dict[str, np.ndarray]) -> int:
    crc = 0
    for name in _ARRAYS:
        a = np.ascontiguousarray(arrays[name])
        crc = zlib.crc32(name.encode() + str(a.dtype).encode() + str(a.shape).encode(), crc)
        crc = zlib.crc32(a.tobytes(), crc)
    return crc


def save_map(sweeper: SpaceSweeper, path: str | os.PathLike) -> None:
    """Write the whole map (tree, contact sets, parameters) atomically to an .npz file."""
    t = sweeper.tree
    sets = sweeper.contact_sets()
    arrays = {
        "codes": t.codes, "levels": t.levels, "states": t.states, "ijk": t.ijk,
        "mem_ijk": sweeper._mem_ijk, "mem_set": sweeper._mem_set,
        "smp_pts": sweeper._smp_pts, "smp_set": sweeper._smp_set,
    }
    meta = {
        "format": np.array(FORMAT), "version": np.array(FORMAT_VERSION),
        "dims": np.array(t.dims), "volume_min": t.volume_min, "volume_max": t.volume_max,
        "min_node_size": np.array(t.min_node_size),
        "threshold": np.array(sweeper.contact_extent_threshold),
        "merge": np.array(sweeper.merge_enabled), "n_updates": np.array(sweeper.n_updates),
        "next_id": np.array(sweeper._next_id),
        "set_ids": np.array([s.id for s in sets], np.int64),
        "set_status": np.array([_SET_STATUS.index(s.status) for s in sets], np.int8),
        "set_created": np.array([s.created_update for s in sets], np.int64),
        "set_links": np.array(["|".join(s.links) for s in sets], dtype=str),
        "checksum": np.array(_checksum(arrays), np.uint64),
    }
    path = Path(path)
    # a fresh temporary name (O_EXCL: never an existing file or a planted symlink), renamed
    # over the target at the end: a reader sees the old map or the new one, never half
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez_compressed(fh, **arrays, **meta)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def is_map_file(path: str | os.PathLike) -> bool:
    """True if `path` is a space-sweeper map file of any version (safe to replace by a save);
    False for anything else, readable or not."""
    try:
        with np.load(Path(path), allow_pickle=False) as z:
            return "format" in z.files and str(z["format"]) == FORMAT
    except Exception:  # not an npz, not readable, a plain .npy (no context manager): no
        return False


def load_map(sweeper: SpaceSweeper, path: str | os.PathLike) -> None:
    """Replace `sweeper`'s map by a saved one. A missing, truncated, corrupt or other-version
    file raises MapError and leaves the current map untouched."""
    try:
        with np.load(Path(path), allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except Exception as exc:  # any read failure (truncated zip, bad CRC, ...) is a bad file
        raise MapError(f"cannot read map file {path}: {exc}") from exc
    new = _rebuild(data, str(path))
    sweeper.__dict__.update(new.__dict__)


def _rebuild(data: dict, where: str) -> SpaceSweeper:
    need = {*_ARRAYS, "format", "version", "dims", "volume_min", "volume_max", "min_node_size",
            "threshold", "checksum", "set_ids", "set_status", "set_created", "set_links"}
    missing = need - set(data)
    if missing:
        raise MapError(f"{where}: not a space-sweeper map (missing {sorted(missing)})")
    if str(data["format"]) != FORMAT or int(data["version"]) != FORMAT_VERSION:
        raise MapError(f"{where}: format {data['format']!s} v{int(data['version'])}, "
                       f"expected {FORMAT} v{FORMAT_VERSION}")
    if int(data["checksum"]) != _checksum(data):
        raise MapError(f"{where}: checksum mismatch (file corrupt)")
    sw = SpaceSweeper(int(data["dims"]), data["volume_min"], data["volume_max"],
                      float(data["min_node_size"]), float(data["threshold"]),
                      bool(data.get("merge", True)))
    n = data["codes"].shape[0]
    if not (n >= 1 and data["levels"].shape == (n,) and data["states"].shape == (n,)
            and data["ijk"].shape == (n, sw.dims)
            and data["mem_ijk"].shape == (data["mem_set"].shape[0], sw.dims)
            and data["smp_pts"].shape == (data["smp_set"].shape[0], sw.dims)):
        raise MapError(f"{where}: inconsistent array shapes")
    if np.any(data["states"] > CONTACT) or np.any(data["levels"] > sw.tree.depth):
        raise MapError(f"{where}: state or level out of range")
    if np.any(np.diff(data["codes"].astype(np.uint64)) == 0) or np.any(
            data["codes"][1:] < data["codes"][:-1]):
        raise MapError(f"{where}: leaf table not strictly sorted")
    t: SpatialTree = sw.tree
    t.codes = data["codes"].astype(np.uint64)
    t.levels = data["levels"].astype(np.uint8)
    t.states = data["states"].astype(np.uint8)
    t.ijk = data["ijk"].astype(t.ijk.dtype)
    sw._mem_ijk = data["mem_ijk"].astype(np.int64)
    sw._mem_set = data["mem_set"].astype(np.int64)
    sw._smp_pts = data["smp_pts"].astype(float)
    sw._smp_set = data["smp_set"].astype(np.int64)
    sw.n_updates = int(data.get("n_updates", 0))
    sw._next_id = int(data.get("next_id", 0))
    for sid, st, created, links in zip(data["set_ids"], data["set_status"], data["set_created"],
                                       data["set_links"], strict=True):
        links_t = tuple(x for x in str(links).split("|") if x)
        sw._sets[int(sid)] = ContactSet(int(sid), links_t, int(created), _SET_STATUS[int(st)])
    sw._refresh_stats(set(sw._sets))
    return sw


def export_contacts_csv(sweeper: SpaceSweeper, path: str | os.PathLike,
                        world_to_object: np.ndarray | None = None) -> int:
    """contacts.csv: header `x,y,z,size`, one row per CONTACT leaf (centre and edge length in m;
    z = 0 in 2D), optionally in an object frame given by a 4x4 world→object transform.
    Returns the number of rows."""
    centres, sizes, states = sweeper.leaves()
    m = states == CONTACT
    pts = centres[m]
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    if world_to_object is not None:
        T = np.asarray(world_to_object, float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise MapError("world_to_object must be a finite 4x4 transform")
        pts = pts @ T[:3, :3].T + T[:3, 3]
    buf = io.StringIO()
    buf.write("x,y,z,size\n")
    for (x, y, z), s in zip(pts, sizes[m], strict=True):
        buf.write(f"{x:.6f},{y:.6f},{z:.6f},{s:.6f}\n")
    Path(path).write_text(buf.getvalue())
    return int(m.sum())


_COLOURS = {0: "#d9d9d9", 1: "#ffffff", 2: "#f4a261", 3: "#d62828"}


def plot_map(sweeper: SpaceSweeper, path: str | os.PathLike, title: str = "") -> None:
    """PNG of the map: 2D leaves as coloured squares; 3D non-empty nodes as a scatter."""
    # matplotlib only when a plot is asked for (~2.5 s of import; the mapper never plots)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Patch, Rectangle

    centres, sizes, states = sweeper.leaves()
    fig = plt.figure(figsize=(6, 6))
    if sweeper.dims == 2:
        ax = fig.add_subplot(111)
        rects = [Rectangle(c - s / 2, s, s) for c, s in zip(centres, sizes, strict=True)]
        pc = PatchCollection(rects, facecolor=[_COLOURS[int(s)] for s in states],
                             edgecolor="#999999", linewidth=0.2)
        ax.add_collection(pc)
        ax.set_xlim(sweeper.tree.volume_min[0], sweeper.tree.volume_max[0])
        ax.set_ylim(sweeper.tree.volume_min[1], sweeper.tree.volume_max[1])
        ax.set_aspect("equal")
    else:
        ax = fig.add_subplot(111, projection="3d")
        for st in (2, 3):
            m = states == st
            ax.scatter(*centres[m].T, s=2, c=_COLOURS[st])
    ax.legend(handles=[Patch(color=_COLOURS[i], label=n) for i, n in enumerate(STATE_NAMES)],
              loc="upper right", fontsize=7)
    ax.set_title(title or f"space-sweeping map, {sweeper.n_nodes()} nodes")
    fig.savefig(Path(path), dpi=120)
    plt.close(fig)
