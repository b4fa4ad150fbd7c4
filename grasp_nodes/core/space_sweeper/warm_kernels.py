"""Compile the mapper's numba kernels into numba's on-disk cache before anything needs them.

The kernels (tree_kernels, finger_geometry) are ``njit(cache=True)``: the first process that
calls one compiles it (~40 s of CPU for all of them, 2-D and 3-D, on this machine) and writes
the cache beside the source; every later process loads it in well under a second. Without a
warm cache each process that starts before the cache exists (a test worker, every mapper node
a test launches) compiles them again. ``python -m grasp_nodes.core.space_sweeper.warm_kernels``
(`make test` runs it once per change of the kernel sources) runs one short 2-D and one 3-D
sweep that call every kernel, so they are all compiled and cached.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from grasp_nodes.core.space_sweeper.finger_geometry import FingerModel
from grasp_nodes.core.space_sweeper.space_sweeper import SpaceSweeper
from grasp_nodes.core.space_sweeper.tree_kernels import kernels_on

HALF_EXTENT_M = 0.12  # a volume the default two-link finger sweeps through
N_POSES = 8  # poses around the centre, every other one touching (open, then refine, sets)


def _base(dims: int, yaw: float) -> np.ndarray:
    """Finger base on a 100 mm circle, pointing at the centre: (x, y, yaw) or a 4x4 transform."""
    x, y, heading = 0.1 * np.cos(yaw), 0.1 * np.sin(yaw), yaw + np.pi
    if dims == 2:
        return np.array([x, y, heading])
    c, s = np.cos(heading), np.sin(heading)
    pose = np.eye(4)
    pose[:2, :2] = [[c, -s], [s, c]]
    pose[:3, 3] = [x, y, 0.0]
    return pose


def warm() -> bool:
    """Call every kernel once in 2-D and 3-D; False when numba is absent or switched off."""
    if not kernels_on():
        return False
    model = FingerModel()
    for dims in (2, 3):
        sweeper = SpaceSweeper(dims, [-HALF_EXTENT_M] * dims, [HALF_EXTENT_M] * dims)
        for k, yaw in enumerate(np.linspace(0.0, np.pi, N_POSES)):
            sweeper.update(model.pose(_base(dims, yaw), (0.0, 0.7)),
                           {"distal": True} if k % 2 else False)
        sweeper.finalize()
        probe = np.zeros((4, dims))
        sweeper.is_free(probe)
        sweeper.state_at(probe)
        sweeper.free_leaves()
        sweeper.leaves()
    return True


def main() -> int:
    start = time.process_time()
    if not warm():
        print("space_sweeper kernels: numba not in use, nothing to compile")
        return 0
    print(f"space_sweeper kernels compiled and cached ({time.process_time() - start:.1f} s CPU)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
