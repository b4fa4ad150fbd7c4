"""The import layers hold (docs/design.md "Layers", issue #12 part 2).

core <- libraries (sim_bridge, the bag file format) <- adapters (nodes) <- tools (cli, launch,
experiments): `.importlinter` states the contracts and `lint-imports` checks them; every module
must belong to a layer (else it could import anything); and the node modules, the ROS
conversions and core import with pybullet made unimportable (the one exception is the
simulator's own driver, sim_bridge.node).
"""

from __future__ import annotations

import ast
import configparser
import subprocess
import sys
from pathlib import Path

import pytest
from no_simulator import REFUSE_PYBULLET

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("grasp_nodes", "sim_bridge")
CONTRACTS = ROOT / ".importlinter"

# Run in a fresh interpreter: a finder refuses pybullet (and so sim_bridge, whose package
# imports it), then every module named on the command line is imported.
WITHOUT_PYBULLET = REFUSE_PYBULLET + """
failed = {}
for name in sys.argv[1:]:
    try:
        importlib.import_module(name)
    except Exception as exc:  # report every module, not only the first
        failed[name] = f"{type(exc).__name__}: {exc}"
loaded = sorted(m for m in sys.modules if m.split(".")[0] in ("pybullet", "sim_bridge"))
print(failed or "", loaded or "")
sys.exit(1 if failed or loaded else 0)
"""


def _modules(package: str) -> list[str]:
    """Every module below ``package``, from its files (importing them is the test's job)."""
    names = []
    for path in sorted((ROOT / package).rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        if len(parts) > 1:
            names.append(".".join(parts))
    return names


def _layer_entries() -> list[str]:
    cfg = configparser.ConfigParser()
    cfg.read(CONTRACTS)
    layers = cfg["importlinter:contract:layers"]["layers"]
    return [m.strip() for line in layers.splitlines()
            for m in line.replace("|", ":").split(":") if m.strip()]


@pytest.mark.unit
def test_import_contracts_are_kept():
    lint = Path(sys.executable).with_name("lint-imports")  # the venv's (requirements.in)
    out = subprocess.run([str(lint), "--no-cache", str(CONTRACTS)], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-2000:]
    assert "0 broken" in out.stdout


@pytest.mark.unit
def test_every_module_is_in_a_layer():
    entries = _layer_entries()
    unlayered = [m for m in _modules("grasp_nodes") + _modules("sim_bridge")
                 if not any(m == e or m.startswith(e + ".") for e in entries)]
    assert unlayered == [], f"add these to a layer of {CONTRACTS.name}: {unlayered}"


@pytest.mark.unit
def test_nodes_conversions_and_core_import_without_pybullet():
    names = [m for m in _modules("grasp_nodes")
             if m.startswith(("grasp_nodes.nodes.", "grasp_nodes.core.", "grasp_nodes.bag."))]
    names += ["grasp_nodes.ros_conversions", "grasp_nodes.dds"]
    assert "grasp_nodes.nodes.skill_executor_node" in names
    out = subprocess.run([sys.executable, "-c", WITHOUT_PYBULLET, *names], cwd=ROOT,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-4000:]


@pytest.mark.unit
def test_the_blocking_finder_does_block():
    """The check above can fail: the simulator does not import under the same finder."""
    out = subprocess.run([sys.executable, "-c", WITHOUT_PYBULLET, "sim_bridge.world"],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 1 and "made unimportable" in out.stdout, out.stdout + out.stderr


def _private_imports(path: Path, root: Path = ROOT) -> list[str]:
    """`from M import _name` of a module's private name in the file at ``path``."""
    tree = ast.parse(path.read_text(), str(path))
    return [f"{path.relative_to(root)}:{node.lineno}: from {node.module} import {alias.name}"
            for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.module
            for alias in node.names
            if alias.name.startswith("_") and not alias.name.startswith("__")]


def test_no_module_imports_another_modules_private_names():
    """Issue #12 part 3: a private name (leading underscore) stays in its module; what another
    module needs is public, so its owner knows it is used."""
    found = [hit for package in PACKAGES for path in sorted((ROOT / package).rglob("*.py"))
             for hit in _private_imports(path)]
    assert not found, "\n".join(found)


def test_the_private_import_check_finds_one(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text("import os\nfrom grasp_nodes.core.stats import _hidden, wilson_interval\n")
    assert _private_imports(probe, tmp_path) == [
        "probe.py:2: from grasp_nodes.core.stats import _hidden"]


@pytest.mark.unit
def test_registering_the_skills_leaves_the_mapper_unloaded():
    """Every process that registers the skills (a sweep worker, each node, the CLI) starts
    without the mapper's numba and scipy.spatial (~0.5 s of imports); the exploration stroke
    loads them when a stroke begins."""
    code = ("import sys, grasp_nodes.core.skills, grasp_nodes.experiments.trial; "
            "print(sorted(m for m in ('numba', 'grasp_nodes.core.space_sweeper') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-4000:]
    assert out.stdout.strip() == "[]"
