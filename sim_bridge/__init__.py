"""sim_bridge: pybullet simulation of hands, arm, objects and sensors (ROS-free but node.py)."""

import ctypes as _ctypes
import os as _os
import sys as _sys


def _flush_c_stdio() -> None:
    """fflush(NULL): without it a block-buffered C stdout (a pipe, a file: sweep workers,
    `--json` into a file) prints the banner at exit, after fd 1 was restored."""
    try:
        _ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # no C library to ask: the banner may still show
        pass


def _import_pybullet_quietly() -> None:
    """pybullet prints its build time at import (from C; this build on stderr, others on
    stdout); keep `--json` output and sweep logs clean by importing it once here with fds 1
    and 2 pointed at /dev/null."""
    if "pybullet" in _sys.modules:
        return
    _sys.stdout.flush()
    _sys.stderr.flush()
    saved = {fd: _os.dup(fd) for fd in (1, 2)}
    devnull = _os.open(_os.devnull, _os.O_WRONLY)
    try:
        for fd in saved:
            _os.dup2(devnull, fd)
        import pybullet  # noqa: F401

        _flush_c_stdio()  # the banner sits in C's stdout buffer when stdout is no terminal
    finally:
        for fd, copy in saved.items():
            _os.dup2(copy, fd)
            _os.close(copy)
        _os.close(devnull)


_import_pybullet_quietly()
