"""One in-process trial per request per test session, shared by every xdist worker.

Several modules assert on the same in-process trial: test_ros_path.py compares each skill's
template trial with its ROS twin, test/launch/test_back_to_back_trials.py compares graph trials
with in-process ones, and the skill modules assert what those template trials do. An in-process
trial is deterministic (lockstep physics, seeded scene: test_worker_reuse.py, test_sweep.py), so
running the same request twice in one session gives the same record twice at the cost of a
second simulation. `cached_trial` runs a request once: the first caller runs it under a file
lock and writes its record (JSON, as `grasp trial --json` prints it); a caller on another worker
that asks meanwhile waits for that record instead of simulating it a second time; later callers
read it. Every caller still asserts on the record itself, so no check is lost; only the repeated
simulation is.

The store is a temporary directory of the run (made before the xdist workers start, removed at
the end), so a record never outlives the code that made it.
"""

from __future__ import annotations

import fcntl
import hashlib
import inspect
import json
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["cached_trial", "close_store", "open_store", "stored_once", "trial_key"]

# the store's directory, made by the controlling pytest process (`open_store`, from
# test/conftest.py) before xdist starts its workers, which inherit the variable
STORE_ENV = "GRASP_TEST_TRIAL_CACHE"


def open_store() -> None:
    """Make this run's store (the controlling process only; workers inherit STORE_ENV)."""
    os.environ[STORE_ENV] = tempfile.mkdtemp(prefix="grasp_trial_cache_")


def close_store() -> None:
    path = os.environ.pop(STORE_ENV, None)
    if path:
        shutil.rmtree(path, ignore_errors=True)


def trial_key(*args, **kwargs) -> str:
    """The request's identity: run_trial's arguments with its defaults resolved the way
    plan_trial resolves them (hand, offset, params, mount), so `run_trial("x", "o")` and
    `run_trial("x", "o", hand=<its default hand>, params={})` are one trial."""
    from grasp_nodes.core.skills.base import get_skill_class
    from grasp_nodes.experiments.trial import default_mount, parse_offset, plan_trial

    # run_trial takes plan_trial's arguments and hands them to it
    bound = inspect.signature(plan_trial).bind(*args, **kwargs)
    bound.apply_defaults()
    a = dict(bound.arguments)
    a["hand"] = a["hand"] or get_skill_class(a["skill"]).hands[0]
    a["offset"] = [float(v) for v in parse_offset(a["offset"])]
    a["params"] = a["params"] or {}
    a["mount"] = a["mount"] or default_mount(a["hand"])
    return json.dumps(a, sort_keys=True)


def stored_once(path: Path, compute: Callable[[], Any]) -> Any:
    """compute()'s result kept as JSON at `path`, computed at most once per store: the first
    caller computes it under a file lock beside `path` and writes it whole; a caller that asks
    meanwhile waits for it, later callers read it."""
    with open(path.with_suffix(".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # a concurrent asker waits for the one computation
        if not path.exists():
            tmp = path.with_suffix(".tmp")
            tmp.write_text(json.dumps(compute()))
            os.replace(tmp, path)  # never a half-written result
    return json.loads(path.read_text())


def cached_trial(*args, **kwargs) -> dict:
    """`run_trial(*args, **kwargs)`, simulated at most once per session (module doc); a fresh
    dict on every call, as JSON gives it (tuples read back as lists, like a ROS record's).
    Without a store (a module run outside this suite's conftest) it simply runs the trial."""
    from grasp_nodes.experiments.trial import run_trial

    store = os.environ.get(STORE_ENV)
    if not store or not os.path.isdir(store):
        return json.loads(json.dumps(run_trial(*args, **kwargs)))
    key = trial_key(*args, **kwargs)
    path = Path(store) / (hashlib.sha256(key.encode()).hexdigest()[:32] + ".json")
    stored = stored_once(path, lambda: {"key": key, "record": run_trial(*args, **kwargs)})
    assert stored["key"] == key, (stored["key"], key)  # a hash collision would show here
    return stored["record"]
