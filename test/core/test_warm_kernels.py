"""The numba warm-up `make test` runs before the suite calls every mapper kernel it caches."""

from __future__ import annotations

import pytest

from grasp_nodes.core.space_sweeper import warm_kernels
from grasp_nodes.core.space_sweeper.tree_kernels import KERNELS, kernels_on

pytestmark = pytest.mark.unit


@pytest.mark.skipif(not kernels_on(), reason="numba not installed or switched off")
def test_warm_up_compiles_every_tree_kernel():
    assert warm_kernels.warm()
    # a dispatcher that has run holds its compiled signature(s); cached ones load the same way
    assert all(fn.signatures for name, fn in KERNELS.items() if name != "slack_eps")


def test_main_reports_and_exits_zero(capsys):
    assert warm_kernels.main() == 0
    assert "space_sweeper kernels" in capsys.readouterr().out
