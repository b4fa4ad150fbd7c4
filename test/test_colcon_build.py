"""colcon builds both packages in a workspace exactly as the README says, the install layout is
ROS-conventional, and a node starts from the install prefix and joins the graph.

The workspace: `make setup`'s (SETUP_WS) when there is one, else a scratch one. make setup
compiles the interfaces with this same command in SETUP_WS and installs the venv's copy from
there, so the interfaces are compiled once per change of msg_defs/ instead of twice (the
compile is ~160 s of CPU on this machine); the test then runs the README's command in it again,
which rebuilds whatever changed in either package and installs both, and checks the result.
"""

from __future__ import annotations

import fcntl
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
VENV = Path(sys.executable).parent.parent
# The README's invocation, run from the workspace root with the repo at src/grasp_nodes.
COLCON_BUILD = ["colcon", "build", "--base-paths", "src/grasp_nodes", "src/grasp_nodes/msg_defs"]
SETUP_WS = ROOT / "build" / "colcon_ws"  # the Makefile's COLCON_WS


def _setup_workspace() -> Path | None:
    """make setup's workspace, if it is this checkout's and its interfaces build is there."""
    link = SETUP_WS / "src" / "grasp_nodes"
    if link.is_symlink() and link.resolve() == ROOT \
            and (SETUP_WS / "build" / "grasp_interfaces" / "CMakeCache.txt").is_file():
        return SETUP_WS
    return None


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    ws = _setup_workspace()
    if ws is None:
        ws = tmp_path_factory.mktemp("colcon_ws")
        (ws / "src").mkdir()
        (ws / "src" / "grasp_nodes").symlink_to(ROOT)
    # make setup's workspace is shared by every test run in this checkout: one at a time
    with open(ws / "test.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield _build(ws)


def _build(ws: Path) -> tuple[Path, dict]:
    env = dict(os.environ)
    env["PATH"] = f"{VENV / 'bin'}:{env['PATH']}"
    # The ROS underlay here is the venv (PyPI wheels) instead of /opt/ros/jazzy.
    env["AMENT_PREFIX_PATH"] = str(VENV)
    env["CMAKE_PREFIX_PATH"] = str(VENV)
    # colcon-cmake runs make with -jN -lN (N = cores) unless MAKEFLAGS sets the jobs: the load
    # limit -lN keeps make at one job whenever the machine's load exceeds N, which on these
    # 2 shared cores is always during the suite (the other xdist worker, the simulations), and
    # made the interfaces build serial. -jN alone is the same build with N compile jobs.
    env["MAKEFLAGS"] = f"-j{os.cpu_count() or 2}"
    proc = subprocess.run(
        [*COLCON_BUILD, "--cmake-args", "-DBUILD_TESTING=OFF",
         f"-DPython3_EXECUTABLE={VENV / 'bin' / 'python'}"],
        cwd=ws, env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    # both packages built and installed by this command (in make setup's workspace too)
    for pkg in ("grasp_interfaces", "grasp_nodes"):
        assert f"Finished <<< {pkg}" in proc.stdout, proc.stdout[-3000:]
    return ws, env


# In a scratch workspace the fixture builds the C++ interfaces (colcon, ~3 min quiet, 18 min at
# load 10): the suite-wide 300 s limit would cut the build, not catch a hang; the build's own
# subprocess timeout (900 s) does that. In make setup's workspace it is an incremental build.
pytestmark = [pytest.mark.timeout(960), pytest.mark.long(180)]


def _in_prefix(ws: Path, env: dict, command: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(["sh", "-c", f". install/setup.sh && {command}"], cwd=ws, env=env,
                          capture_output=True, text=True, **kw)


@pytest.mark.integration
def test_install_layout_is_ros_conventional(workspace):
    ws, _ = workspace
    share = ws / "install" / "grasp_nodes" / "share"
    assert (share / "ament_index" / "resource_index" / "packages" / "grasp_nodes").is_file()
    assert (share / "grasp_nodes" / "package.xml").is_file()
    assert (share / "grasp_nodes" / "config" / "fastdds_localhost.xml").is_file()
    assert list((share / "grasp_nodes" / "config").glob("*.yaml"))
    assert list((share / "grasp_nodes" / "launch").glob("*.launch.py"))
    lib = ws / "install" / "grasp_nodes" / "lib" / "grasp_nodes"
    for exe in ("sim_bridge", "contact_detector", "space_sweeper", "skill_executor", "grasp"):
        assert (lib / exe).is_file(), exe  # where `ros2 run grasp_nodes <exe>` looks
    iface = ws / "install" / "grasp_interfaces" / "share" / "grasp_interfaces"
    assert (iface / "msg" / "ContactState.msg").is_file()


@pytest.mark.integration
def test_node_runs_from_install_prefix(workspace):
    ws, env = workspace
    proc = _in_prefix(ws, env, "python -c 'import grasp_interfaces, grasp_nodes; "
                      "print(grasp_interfaces.__file__); print(grasp_nodes.__file__)'",
                      timeout=60)
    assert proc.returncode == 0, proc.stderr
    iface_path, pkg_path = proc.stdout.split()
    assert str(ws / "install") in iface_path  # the workspace's build, not the venv's
    assert str(ws / "install") in pkg_path
    node = subprocess.Popen(
        ["sh", "-c", ". install/setup.sh && exec install/grasp_nodes/lib/grasp_nodes/"
         "contact_detector --ros-args -r __node:=colcon_probe"],
        cwd=ws, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        seen = False
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not seen:
            probe = subprocess.run(
                [sys.executable, "-c",
                 "import rclpy,time;rclpy.init();n=rclpy.create_node('probe');"
                 "t=time.time()\nwhile time.time()-t<3 and 'colcon_probe' not in "
                 "[x for x,_ in n.get_node_names_and_namespaces()]: time.sleep(0.1)\n"
                 "print([x for x,_ in n.get_node_names_and_namespaces()])"],
                capture_output=True, text=True, timeout=30)
            seen = "colcon_probe" in probe.stdout
            assert node.poll() is None, node.stdout.read()
        assert seen, "the node started from the colcon prefix never joined the graph"
    finally:
        node.terminate()
        try:
            node.wait(timeout=10)
        except subprocess.TimeoutExpired:
            node.kill()
            node.wait()
