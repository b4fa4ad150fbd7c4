"""Keep DDS on this machine by default, and hand out ROS domain ids that don't collide.

Fast DDS's defaults use every network interface. grasp_nodes ships a profile that restricts
it to UDP on 127.0.0.1, without shared memory (config/fastdds_localhost.xml says why). Every
launcher, CLI command and test applies it before any rclpy participant exists, unless the user
already points FASTDDS_DEFAULT_PROFILES_FILE somewhere else (a real robot network keeps its own
profile).
"""

from __future__ import annotations

import fcntl
import os
import random
import sys
from collections.abc import Mapping, MutableMapping
from pathlib import Path

from grasp_nodes.core.errors import ConfigError

PROFILE_NAME = "fastdds_localhost.xml"
PROFILE_VARS = ("FASTDDS_DEFAULT_PROFILES_FILE", "FASTRTPS_DEFAULT_PROFILES_FILE")
MAX_DOMAIN_ID = 232  # Fast DDS: highest domain whose RTPS ports fit below 65535
PROJECT_ROOT = Path(__file__).resolve().parents[1]
_DOMAIN_LOCK_DIR = Path(os.environ.get("TMPDIR", "/tmp")) / "grasp_nodes_domains"
_DOMAIN_RANGE = range(101, MAX_DOMAIN_ID + 1)  # above the ids people pick by hand


def default_profile() -> Path:
    """The loopback-only Fast DDS profile: the source tree's, else the installed share one."""
    candidates = [PROJECT_ROOT / "config" / PROFILE_NAME,
                  Path(sys.prefix) / "share" / "grasp_nodes" / "config" / PROFILE_NAME]
    try:  # ament_index exists only where ROS is installed as a distro (not on every pip venv)
        from ament_index_python.packages import get_package_share_directory

        candidates.append(Path(get_package_share_directory("grasp_nodes")) / "config"
                          / PROFILE_NAME)
    except Exception:
        pass
    for path in candidates:
        if path.is_file():
            return path
    raise ConfigError("no Fast DDS profile found (looked for "
                      + ", ".join(map(str, candidates)) + ")")


def dds_env(base: Mapping[str, str] | None = None) -> dict[str, str]:
    """Both profile variables, keeping a profile the user (or `base`) already names."""
    base = os.environ if base is None else base
    profile = base.get(PROFILE_VARS[0]) or base.get(PROFILE_VARS[1]) or str(default_profile())
    return {var: profile for var in PROFILE_VARS}


def localhost_dds_env(env: MutableMapping[str, str] | None = None) -> MutableMapping[str, str]:
    """Apply `dds_env` to `env` (default: this process; effective before its first DDS use)."""
    env = os.environ if env is None else env
    env.update(dds_env(env))
    return env


apply_dds_env_here = localhost_dds_env


class DomainClaim:
    """A ROS_DOMAIN_ID held exclusively (among users of this class) until released.

    Exclusivity is an flock on /tmp/grasp_nodes_domains/<id>.lock, so parallel test sessions
    and launchers on one machine never share a domain; the kernel drops the lock if the holder
    dies.
    """

    def __init__(self, domain_id: int, fd: int | None) -> None:
        self.id = domain_id
        self._fd = fd

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> DomainClaim:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def claim_domain_id(preferred: int | None = None) -> DomainClaim:
    """Claim `preferred` (not locked, taken as given) or a free id in 101..232."""
    if preferred is not None:
        return DomainClaim(preferred, None)
    _DOMAIN_LOCK_DIR.mkdir(parents=True, exist_ok=True)
    ids = list(_DOMAIN_RANGE)
    random.shuffle(ids)
    for domain_id in ids:
        fd = os.open(_DOMAIN_LOCK_DIR / f"{domain_id}.lock", os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        return DomainClaim(domain_id, fd)
    raise ConfigError(f"no free ROS domain id in {_DOMAIN_RANGE.start}..{_DOMAIN_RANGE.stop - 1}")
