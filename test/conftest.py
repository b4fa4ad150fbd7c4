"""Session-wide test environment: loopback-only DDS and a ROS domain of our own.

Set before any test imports rclpy, and inherited by every process a test starts. The domain
claim (a lock file) is held for the whole session, so parallel test runs never cross-talk.
"""

import os

import timeline
import trial_cache
from timeline import pytest_runtest_protocol  # noqa: F401 - the per-test timeline's hook

from grasp_nodes.dds import claim_domain_id, localhost_dds_env

pytest_plugins = ("suite_watchdog",)  # a stuck test or worker ends with its stacks printed

localhost_dds_env(os.environ)
_SESSION_DOMAIN = claim_domain_id()
os.environ["ROS_DOMAIN_ID"] = str(_SESSION_DOMAIN.id)
os.environ.setdefault("MPLBACKEND", "Agg")


def pytest_configure(config) -> None:
    """The run's in-process trial store (test/trial_cache.py), made by the controlling process
    only: xdist workers (`workerinput`) inherit its directory through the environment."""
    if not timeline.is_worker(config):
        trial_cache.open_store()
    timeline.configure(config)


def pytest_unconfigure(config) -> None:
    if not timeline.is_worker(config):
        trial_cache.close_store()


def pytest_terminal_summary(terminalreporter, config) -> None:
    timeline.terminal_summary(terminalreporter, config)


def _module_estimate_s(item) -> float:
    marker = item.get_closest_marker("long")
    return float(marker.args[0]) if marker is not None and marker.args else 0.0


def pytest_collection_modifyitems(config, items) -> None:
    """Longest modules first, by their ``long(seconds)`` marker; then the other modules that
    start processes or scenes; the fast `unit`-only modules last, in collection order.

    `make test` runs two xdist workers with ``--dist loadfile --no-loadscope-reorder``, which
    hand out whole modules in this order. xdist's default order (most tests first) put the
    few-test, minutes-long modules (the colcon build, the SDM basin grid) at the very end,
    where one worker ran them alone while the other had finished; started first, they run
    beside the many shorter modules, and the small unit modules at the end let the two workers
    end together (longest-first scheduling). Only the order changes: every test still runs,
    each module's own order is kept.
    """
    estimate: dict[str, float] = {}
    unit_only: dict[str, bool] = {}
    for item in items:
        module = item.nodeid.split("::", 1)[0]
        estimate[module] = max(estimate.get(module, 0.0), _module_estimate_s(item))
        is_unit = item.get_closest_marker("unit") is not None \
            and item.get_closest_marker("integration") is None
        unit_only[module] = unit_only.get(module, True) and is_unit

    def key(item) -> tuple[float, bool]:
        module = item.nodeid.split("::", 1)[0]
        return -estimate[module], unit_only[module]

    items.sort(key=key)  # stable
