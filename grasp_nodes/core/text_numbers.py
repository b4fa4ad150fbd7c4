"""A number typed as text (an object spec's ``key=value``, a sweep range's ``A:B:STEP``).

One rule for every text field that must hold a finite float: "nan", "inf" and words are
refused with the caller's own typed error (SpecError for specs, GridError for grids), whose
message names where the text came from, so the user sees which field of which string is bad.
"""

from __future__ import annotations

import math

from grasp_nodes.core.errors import GraspNodesError


def finite_number(text: str, where: str, error: type[GraspNodesError]) -> float:
    """``float(text)`` if it is a finite number, else ``error("<where>: <text> is not ...")``."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise error(f"{where}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise error(f"{where}: {text!r} is not a finite number")
    return value
