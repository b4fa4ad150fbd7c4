"""File names inside object specs that arrive through the graph, confined to `mesh_dirs`.

`mesh:path=FILE` (and `compound:path=FILE.yaml`) make the simulator read a file. Through
`/sim/load_scene` anyone on the ROS domain writes the spec, so the sim_bridge node resolves
such a name inside its configured mesh directories (core.confined_paths: relative names only,
no `..`, no symlink leading out, first directory holding the file wins) and hands the
simulation the resolved path. Catalog entries (config/objects.yaml) are the operator's own
files and keep their paths; the CLI and in-process callers name files freely.
"""

from __future__ import annotations

from collections.abc import Sequence

from grasp_nodes.core.confined_paths import ConfinedDir, first_inside
from grasp_nodes.core.errors import PathError, SpecError
from sim_bridge.object_spec import split_keys

FILE_KEYS = {"mesh": (".obj", ".stl"), "compound": (".yaml", ".yml")}  # shape -> suffixes
MAX_FILE_BYTES = 64 * 1024 * 1024  # a request-named mesh is read whole: bound the memory
MAX_SPEC_CHARS = 4096


def confine_spec_paths(spec: str, roots: Sequence[ConfinedDir]) -> str:
    """`spec` with its file name (if its shape reads a file) replaced by the resolved path
    inside `roots`; SpecError if the name is malformed, outside, missing or too big."""
    if not isinstance(spec, str):
        raise SpecError(f"object spec must be a string, got {type(spec).__name__}")
    if len(spec) > MAX_SPEC_CHARS:
        raise SpecError(f"object spec is longer than {MAX_SPEC_CHARS} characters")
    head, colon, body = spec.strip().partition(":")
    suffixes = FILE_KEYS.get(head.strip())
    if suffixes is None or not colon:
        return spec
    keys = split_keys(body, spec)
    if "path" not in keys:
        return spec  # the parser names what is missing
    try:
        path = first_inside(roots, keys["path"], suffixes)
    except PathError as exc:
        raise SpecError(f"{head} path in {spec!r}: {exc} (mesh_dirs)") from None
    if "," in str(path):
        raise SpecError(f"{head} path {path} contains ',': the spec grammar cannot carry it")
    if path.stat().st_size > MAX_FILE_BYTES:
        raise SpecError(f"{head} file {keys['path']!r} is larger than "
                        f"{MAX_FILE_BYTES // 2**20} MiB")
    keys["path"] = str(path)
    return f"{head.strip()}:" + ",".join(f"{k}={v}" for k, v in keys.items())


def spec_roots(directories: Sequence[str]) -> tuple[list[ConfinedDir], list[str]]:
    """The existing directories among `directories` (relative to the working directory) as
    roots, and a note for each one skipped (missing, not a directory; '' entries ignored)."""
    roots, skipped = [], []
    for entry in directories:
        if not str(entry).strip():
            continue
        try:
            roots.append(ConfinedDir.at(entry, "mesh_dirs"))
        except PathError as exc:
            skipped.append(str(exc))
    return roots, skipped
