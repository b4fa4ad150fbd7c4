"""The recorded demo, run once per test session and shared by every xdist worker.

Two modules need a bag of the default graph recorded by launch.recording.GraphRecorder (every
topic, the recorder started once the graph is up): test_ros_path.py asserts what `grasp demo
--record` did and recorded, test/viz/test_viz_bag.py opens such a bag in third-party readers and
serves it to a Foxglove viewer. Both used to run the default graph for it; one run serves both.
The default graph is never idle (its skill executor answers lockstep ticks while no skill
runs: 10 per wall second since session 12, ~0.3 CPU-s per wall second; before that every tick
at once, ~0.8), so each launch of it is a cost of its own.

Through test/trial_cache.py's store (`stored_once`): the first caller runs the demo under a
file lock and writes its result (JSON) beside the bag; a caller on another worker that asks
meanwhile waits for it; later callers read it. Every caller asserts on the result and the bag
itself, so no check is lost. Without the store (a module run outside this suite's conftest) the
demo runs into the directory the caller gives.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

from trial_cache import STORE_ENV, stored_once

__all__ = ["recorded_demo"]

DEMO_TIMEOUT_S = 300.0


def _run_demo_into(bag: Path) -> dict:
    """run_demo(record=bag) on a ROS domain of its own (the caller's module may have a graph on
    the session domain); its output dict, as JSON gives it."""
    from launch_fixtures import claimed_domain

    from grasp_nodes.experiments.demo import run_demo

    with claimed_domain():  # the graph's domain: null in graph.yaml
        return json.loads(json.dumps(run_demo(record=bag, timeout_s=DEMO_TIMEOUT_S)))


def recorded_demo(fallback_dir: Path) -> tuple[dict, Path]:
    """(run_demo's output, the bag it recorded), the demo run at most once per session. The bag
    is shared: read it, never write into it."""
    store = os.environ.get(STORE_ENV)
    if not store or not os.path.isdir(store):
        bag = Path(fallback_dir) / "demo_bag"
        return _run_demo_into(bag), bag
    root = Path(store) / "demo"
    root.mkdir(exist_ok=True)
    bag = root / "bag"

    def record() -> dict:
        shutil.rmtree(bag, ignore_errors=True)  # a failed earlier attempt's partial bag
        return _run_demo_into(bag)

    return stored_once(root / "result.json", record), bag
