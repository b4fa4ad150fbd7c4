"""Where the package's config/ directory is: the source tree, else an installed package.

An installed package (colcon or pip) puts config/ under share/grasp_nodes/ of its prefix
(setup.py data_files); the source tree wins so an editable checkout reads its own files.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

PACKAGE = "grasp_nodes"
SOURCE_CONFIG_DIR = Path(__file__).resolve().parents[2] / "config"


def installed_config_dirs() -> list[Path]:
    """share/grasp_nodes/config under sys.prefix and every AMENT_PREFIX_PATH entry."""
    ament = os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)
    prefixes = [sys.prefix, *filter(None, ament)]
    return [Path(p) / "share" / PACKAGE / "config" for p in prefixes]


def config_dir(subdir: str = "") -> Path:
    """config/<subdir> of the source tree, else of the first installed package that has it.

    Missing everywhere: the source path, so the caller's error names where it looked first.
    """
    for base in [SOURCE_CONFIG_DIR, *installed_config_dirs()]:
        path = base / subdir if subdir else base
        if path.is_dir():
            return path
    return SOURCE_CONFIG_DIR / subdir if subdir else SOURCE_CONFIG_DIR


CONFIG_DIR = config_dir()
