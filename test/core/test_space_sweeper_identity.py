"""The mapper's update on the benchmark trace and on a fixed random sequence gives exactly the
maps of the implementation before the #17 item 4 speed-ups (commit 0101f52).

The regression file (test_space_sweeper_regression.py) pins short traces leaf by leaf; this one
pins the long 3D trace that `bench/bench_space_sweeper.py` times (600 poses, no contact) and a
seeded random 3D sequence with contacts on some updates, by a SHA-256 digest of the leaf table
(Morton codes, levels, states) after every update together with each update's result. The
digests were written by running this file as a script on 0101f52 (before the speed-ups):
`.venv/bin/python test/core/test_space_sweeper_identity.py`. Both the numba kernels and the
pure-numpy fallback must give them.
"""

from __future__ import annotations

import hashlib
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from grasp_nodes.core.space_sweeper import FingerModel, SpaceSweeper, finger_geometry

pytestmark = pytest.mark.unit

BENCH = Path(__file__).resolve().parents[2] / "bench" / "bench_space_sweeper.py"
EXPECTED = {  # digests chained over every update, from 0101f52
    "bench_trace": "9ce36ba5e8e87fa2fa711cd9ed11f009bf179484cd24d10dc99b2c1c96d9fb6a",
    "random_contacts": "048e5c373db7d7c27d0bc18e85081d41ffab8ce2d052980facf1f2678f3eedfe",
}


def _bench_module():
    spec = importlib.util.spec_from_file_location("bench_space_sweeper_for_test", BENCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _random_steps(seed: int = 17, n: int = 150):
    """A seeded sequence of 3D finger poses over the benchmark volume; every 10th touches."""
    rng = np.random.default_rng(seed)
    model = FingerModel()
    steps = []
    for k in range(n):
        yaw, roll = rng.uniform(-np.pi, np.pi), rng.uniform(-0.4, 0.4)
        c, s, cr, sr = np.cos(yaw), np.sin(yaw), np.cos(roll), np.sin(roll)
        T = np.eye(4)
        T[:3, :3] = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ np.array(
            [[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
        T[:3, 3] = rng.uniform([-0.06, -0.06, -0.03], [0.06, 0.06, 0.03])
        contact = [True, {"distal": True}, ["proximal"]][k // 10 % 3] if k % 10 == 9 else False
        steps.append((model.pose(T, rng.uniform([-0.2, 0.0], [0.2, 1.0])), contact))
    return steps


def scenarios() -> dict:
    """name -> (fresh SpaceSweeper, [(pose, contact)])."""
    bench = _bench_module()
    return {
        "bench_trace": (SpaceSweeper(3, bench.VMIN, bench.VMAX, bench.RES),
                        [(p, False) for p in bench.trace()]),
        "random_contacts": (SpaceSweeper(3, bench.VMIN, bench.VMAX, bench.RES),
                            _random_steps()),
    }


def digest(sw: SpaceSweeper, steps) -> str:
    """SHA-256 chained over every update: its result and the whole leaf table after it."""
    h = hashlib.sha256()
    for pose, contact in steps:
        r = sw.update(pose, contact)
        t = sw.tree
        h.update(np.array([r.cells_emptied, -1 if r.new_set is None else r.new_set,
                           len(r.classified), r.open_sets, t.n_leaves], np.int64).tobytes())
        for a in (t.codes, t.levels, t.states, t.ijk.astype(np.int64)):
            h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


@pytest.mark.parametrize("compiled", [True, False], ids=["numba", "numpy"])
@pytest.mark.parametrize("name", list(EXPECTED))
def test_same_maps_as_before(name, compiled, monkeypatch):
    if compiled and not finger_geometry.HAVE_NUMBA:
        pytest.skip("numba not installed")
    monkeypatch.setattr(finger_geometry, "USE_NUMBA", compiled)
    sw, steps = scenarios()[name]
    assert digest(sw, steps) == EXPECTED[name]


if __name__ == "__main__":
    for key, (sweeper, trace_steps) in scenarios().items():
        for use in (True, False):
            finger_geometry.USE_NUMBA = use and finger_geometry.HAVE_NUMBA
            print(key, "numba" if use else "numpy", digest(sweeper if use else
                                                           scenarios()[key][0], trace_steps))
