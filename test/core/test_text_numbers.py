"""The one text-to-number rule of object specs and sweep ranges (core.text_numbers)."""

from __future__ import annotations

import pytest

from grasp_nodes.core.errors import SpecError
from grasp_nodes.core.text_numbers import finite_number
from grasp_nodes.experiments.grid import GridError, parse_range
from sim_bridge.object_spec import parse_object_spec

pytestmark = pytest.mark.unit


@pytest.mark.parametrize("text, value", [("1", 1.0), ("-2.5e-3", -2.5e-3), (" 7 ", 7.0)])
def test_finite_numbers_parse(text, value):
    assert finite_number(text, "here", SpecError) == value


@pytest.mark.parametrize("text, why", [("abc", "is not a number"), ("", "is not a number"),
                                       ("nan", "is not a finite number"),
                                       ("-inf", "is not a finite number")])
def test_bad_text_raises_the_callers_error_naming_where(text, why):
    with pytest.raises(GridError, match=f"^x range: {text!r} {why}$"):
        finite_number(text, "x range", GridError)


def test_specs_and_grids_share_the_rule():
    with pytest.raises(SpecError, match=r"r in 'sphere:r=nan': 'nan' is not a finite number"):
        parse_object_spec("sphere:r=nan")
    with pytest.raises(GridError, match=r"x range '0:nan:1': 'nan' is not a finite number"):
        parse_range("0:nan:1", "x")
