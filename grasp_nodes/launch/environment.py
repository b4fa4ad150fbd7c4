"""The environment every ROS process we start gets: loopback-only DDS, its own domain, and a
working ros-wheels library path.

Why each piece (see ../shared/docs/ros2-on-pip.md):
- Fast DDS uses every interface by default; the project's profile keeps traffic on UDP on
  127.0.0.1 (no shared memory: killed processes leave it corrupt). A user who already points
  FASTDDS_DEFAULT_PROFILES_FILE elsewhere (a real robot network) keeps their choice.
- The ros-wheels bootstrapper re-executes Python once with LD_LIBRARY_PATH set and marks the
  environment with _ROS_WHEELS_BOOTSTRAP_COMPLETE=1, which children inherit. A child must not
  trust that mark (its parent may be another interpreter, or have had its library path
  stripped), so we drop it and let the child's own interpreter bootstrap itself.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

from grasp_nodes.dds import (  # noqa: F401 - re-exported: the launch API's names
    PROFILE_VARS,
    PROJECT_ROOT,
    DomainClaim,
    apply_dds_env_here,
    claim_domain_id,
    dds_env,
    default_profile,
)

BOOTSTRAP_GUARD = "_ROS_WHEELS_BOOTSTRAP_COMPLETE"


def child_env(
    domain_id: int,
    extra: Mapping[str, str] | None = None,
    base: Mapping[str, str] | None = None,
) -> dict[str, str]:
    """Environment for a ROS child process (see the module docstring)."""
    env = dict(os.environ if base is None else base)
    env.update(extra or {})
    env.update(dds_env(env))
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env.pop(BOOTSTRAP_GUARD, None)
    env["PYTHONUNBUFFERED"] = "1"  # lines reach the log prefixer as they are written
    env.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")
    env.setdefault("RCUTILS_LOGGING_BUFFERED_STREAM", "0")
    # glibc gives every thread that allocates its own malloc arena (up to 8 per core): a node
    # on the MultiThreadedExecutor then grows by ~30 MB until each worker thread has one
    # (sim_bridge 136 -> 164 MB over its first ~10 scene changes, flat at 125 MB with one
    # arena). Two arenas keep the RSS flat; the GIL leaves nothing to gain from more.
    env.setdefault("MALLOC_ARENA_MAX", "2")
    paths = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
    if str(PROJECT_ROOT) not in paths:
        paths.append(str(PROJECT_ROOT))
    env["PYTHONPATH"] = os.pathsep.join(paths)
    return env
