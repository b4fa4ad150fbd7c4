"""Reused simulation worlds for long-lived trial workers (issue #17: trials that start instantly).

A fresh trial process pays the imports (~3-4 s on this machine) and a pybullet connection
before its first physics step. A long-lived worker (`grasp_nodes.experiments.sweep`'s local
executor) instead calls `enable_reuse()` once; from then on `trial_world(config)` hands out one
connected `SimWorld` per distinct SimConfig and thread, and every trial rebuilds its scene on
it through `SimWorld.load_scene` (which starts with ``resetSimulation``: no body, constraint,
contact cache or sensor state of the previous trial survives). Results are therefore the same
as in a fresh process; test/experiments/test_worker_reuse.py compares them exactly.

Without `enable_reuse()` (the CLI, tests, nodes) `trial_world` opens a world and closes it on
exit, as before.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict

import sim_bridge  # noqa: F401 - imports pybullet with its build-time banner silenced
from sim_bridge.world import SimConfig, SimWorld

_state = threading.local()  # one pool per thread: a pybullet client is not shared by threads


def _worlds() -> dict[str, SimWorld] | None:
    return getattr(_state, "worlds", None)


def enable_reuse() -> None:
    """From now on this thread's `trial_world` calls share connected worlds."""
    if _worlds() is None:
        _state.worlds = {}


def reuse_enabled() -> bool:
    return _worlds() is not None


def close_all() -> None:
    """Disconnect every pooled world of this thread and switch reuse off."""
    worlds = _worlds()
    _state.worlds = None
    for world in (worlds or {}).values():
        world.close()


def _key(config: SimConfig) -> str:
    return repr(sorted(asdict(config).items()))


@contextmanager
def trial_world(config: SimConfig) -> Iterator[SimWorld]:
    """A world for one trial (or one probe): pooled when reuse is on, else fresh and closed.

    A pooled world whose config a caller changed in place (e.g. ``config.sensors = False``)
    is not handed out again for another config: it is keyed by the config it was made with.
    """
    worlds = _worlds()
    if worlds is None:
        world = SimWorld(config)
        try:
            yield world
        finally:
            world.close()
        return
    key = _key(config)
    world = worlds.get(key)
    if world is not None and (world.client < 0 or _key(world.config) != key):
        world.close()
        world = None
    if world is None:
        world = worlds[key] = SimWorld(SimConfig(**asdict(config)))
    yield world  # the next load_scene rebuilds the whole scene, also after an error
