"""File names a caller sends (a service request, a spec string) resolved inside a fixed root.

Anyone on the ROS domain can call a service, so a path in a request must not reach a file the
node's user can write or read elsewhere. The rule: a request names a file *relative* to a
directory configured at start (a read-only parameter); absolute paths, `..`, empty names, NUL
and control characters are refused, and the name is resolved (every symlink followed) and must
still lie inside the root — a symlink leading out is refused too.

The check is made when the request arrives. Someone who can create symlinks inside the root
between that check and the open could still redirect it, so a root must not be writable by
anyone the node does not trust (docs/design.md, "Threat model").
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from grasp_nodes.core.errors import PathError

MAX_NAME_BYTES = 1024  # a request's relative name: far beyond any sensible file name
MAX_COMPONENT_BYTES = 255  # NAME_MAX of Linux file systems


def check_relative_name(name: object, what: str) -> PurePosixPath:
    """The name as a relative path; PathError if it is not a plain relative file name."""
    if not isinstance(name, str):
        raise PathError(f"{what}: a file name must be a string, got {type(name).__name__}")
    if not name.strip():
        raise PathError(f"{what}: empty file name")
    if "\0" in name:
        raise PathError(f"{what}: the file name contains a NUL byte")
    if any(ord(c) < 32 or ord(c) == 127 for c in name):
        raise PathError(f"{what}: the file name {name!r} contains a control character")
    if len(name.encode("utf-8", "surrogateescape")) > MAX_NAME_BYTES:
        raise PathError(f"{what}: the file name is longer than {MAX_NAME_BYTES} bytes")
    if name.startswith("/"):
        raise PathError(f"{what}: {name!r} is absolute; name a file relative to the directory")
    if name.startswith("~"):
        raise PathError(f"{what}: {name!r}: '~' is not expanded; name a file relative to the "
                        "directory")
    if name.endswith("/"):
        raise PathError(f"{what}: {name!r} names a directory, not a file")
    rel = PurePosixPath(name)
    if ".." in rel.parts:
        raise PathError(f"{what}: {name!r} contains '..'; name a file inside the directory")
    if any(len(part.encode("utf-8", "surrogateescape")) > MAX_COMPONENT_BYTES
           for part in rel.parts):
        raise PathError(f"{what}: a component of {name!r} is longer than "
                        f"{MAX_COMPONENT_BYTES} bytes")
    return rel


@dataclass(frozen=True)
class ConfinedDir:
    """A root directory (resolved, existing) that caller-named files must stay in."""

    root: Path
    what: str  # how messages name the root, e.g. "maps_dir"

    @classmethod
    def at(cls, directory: str | os.PathLike, what: str, create: bool = False) -> ConfinedDir:
        """The root at `directory` (relative to the working directory); PathError if it is
        not a directory (with create=True a missing one is made first)."""
        path = Path(directory).expanduser()
        if not str(directory).strip():
            raise PathError(f"{what}: empty directory")
        try:
            if create:
                path.mkdir(parents=True, exist_ok=True)
            root = path.resolve(strict=True)
        except (OSError, RuntimeError) as exc:
            raise PathError(f"{what} {str(directory)!r}: {exc}") from None
        if not root.is_dir():
            raise PathError(f"{what} {str(directory)!r} is not a directory")
        return cls(root, what)

    def resolve(self, name: object, suffixes: Sequence[str] = (),
                must_exist: bool = False) -> Path:
        """The real path of `name` inside the root.

        suffixes: allowed file name endings (case-insensitive), e.g. (".npz",); must_exist:
        the file must be there (for reading). PathError for anything else."""
        rel = check_relative_name(name, self.what)
        try:
            real = (self.root / rel).resolve(strict=False)  # follows every existing symlink
        except (OSError, RuntimeError) as exc:  # a symlink loop, a name too long for the OS
            raise PathError(f"{self.what}: cannot resolve {name!r}: {exc}") from None
        if real != self.root and not real.is_relative_to(self.root):
            raise PathError(f"{self.what}: {name!r} leads outside {self.root} (symlink)")
        if real == self.root or real.is_dir():
            raise PathError(f"{self.what}: {name!r} is a directory, not a file")
        if suffixes and real.suffix.lower() not in {s.lower() for s in suffixes}:
            raise PathError(f"{self.what}: {name!r} must end in {' or '.join(suffixes)}")
        if must_exist and not real.is_file():
            raise PathError(f"{self.what}: no file {name!r} in {self.root}")
        return real


def first_inside(roots: Iterable[ConfinedDir], name: object, suffixes: Sequence[str] = ()
                 ) -> Path:
    """The first existing file `name` inside one of `roots` (searched in order)."""
    roots = list(roots)
    if not roots:
        raise PathError(f"no directory is configured for {name!r}")
    check_relative_name(name, roots[0].what)  # one message for a malformed name
    misses = []
    for root in roots:
        try:
            return root.resolve(name, suffixes, must_exist=True)
        except PathError as exc:
            misses.append(str(exc))
    if len(roots) == 1:
        raise PathError(misses[0])
    raise PathError("; ".join(misses))
