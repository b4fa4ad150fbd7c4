"""YAML text -> Python data with libyaml's C parser when PyYAML has it (issue #17).

`yaml.safe_load` parses with the pure-Python scanner: ~150-200 ms for one hand description on
this machine, read several times per scene, i.e. most of `SimWorld.load_scene` and about a
second of every trial. `CSafeLoader` parses the same text ~100x faster and builds the same
objects (same safe constructor and resolver; only the scanner/parser is C). Errors are the same
`yaml.YAMLError` subclasses.
"""

from __future__ import annotations

from typing import Any

import yaml

SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def safe_load(text: str | bytes) -> Any:
    """``yaml.safe_load(text)``, parsed by libyaml where available."""
    return yaml.load(text, Loader=SAFE_LOADER)  # a safe loader (C or Python)
