"""YAML text <-> Python data with libyaml's C parser and emitter when PyYAML has them (issue #17).

`yaml.safe_load` parses with the pure-Python scanner: ~150-200 ms for one hand description on
this machine, read several times per scene, i.e. most of `SimWorld.load_scene` and about a
second of every trial. `CSafeLoader` parses the same text ~100x faster and builds the same
objects (same safe constructor and resolver; only the scanner/parser is C). Errors are the same
`yaml.YAMLError` subclasses. `CSafeDumper` likewise writes the same text as `yaml.safe_dump`
~6x faster (the recorder rewrites metadata.yaml on every flush: 2.9 -> 0.5 ms).
"""

from __future__ import annotations

from typing import Any

import yaml

SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
SAFE_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def safe_load(text: str | bytes) -> Any:
    """``yaml.safe_load(text)``, parsed by libyaml where available."""
    return yaml.load(text, Loader=SAFE_LOADER)  # a safe loader (C or Python)


def safe_dump(data: Any, **options: Any) -> str:
    """``yaml.safe_dump(data, **options)``, emitted by libyaml where available."""
    return yaml.dump(data, Dumper=SAFE_DUMPER, **options)
