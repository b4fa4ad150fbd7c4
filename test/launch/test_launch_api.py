"""The launch API: process and composed graphs exchanging a custom message and a custom
service, readiness, death of a required node, respawn, strict graph files, child environment."""

from __future__ import annotations

import importlib.util
import io
import math
import os
import queue
import re
import signal
import subprocess
import sys
import textwrap
import threading
import time
import types
from pathlib import Path

import launch_fixtures
import psutil
import pytest
import yaml
from grasp_interfaces.msg import SkillFeedback
from grasp_interfaces.srv import SetThreshold

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.launch import (
    GraphSpec,
    NodeDiedError,
    NodeSpec,
    ReadinessTimeoutError,
    child_env,
    graph_from_dict,
    load_graph,
)
from grasp_nodes.launch.environment import BOOTSTRAP_GUARD, PROFILE_VARS, default_profile
from grasp_nodes.launch.process_launcher import ros_args, write_inline_params

pytestmark = pytest.mark.integration
TEST_DIR = launch_fixtures.TEST_DIR
ros_domain = launch_fixtures.ros_domain
ros_probe = launch_fixtures.ros_probe
start_graph = launch_fixtures.start_graph

ROOT = Path(__file__).resolve().parents[2]
FEEDBACK = "/test/feedback"


class Sink(io.StringIO):
    """Thread-safe enough for the prefixer (it writes under its own lock)."""

    def lines(self) -> list[str]:
        return self.getvalue().splitlines()


def talker_listener(tmp_path: Path, talker_entry: str, listener_entry: str) -> GraphSpec:
    params = tmp_path / "talker.yaml"
    params.write_text("/**:\n  ros__parameters:\n    skill_name: from_file\n    rate_hz: 20.0\n")
    remap = {"feedback": FEEDBACK}
    return GraphSpec(nodes=(
        NodeSpec("talker", talker_entry, namespace="lab", param_files=(params,),
                 remaps=remap, wait_topics=(FEEDBACK,), wait_services=("set_threshold",)),
        NodeSpec("listener", listener_entry, namespace="lab",
                 parameters={"threshold_name": "piezo_v", "threshold_value": 0.75},
                 remaps=remap),
    ))


def exchange(probe) -> None:
    """Custom message from the talker, custom service answered by it (both ways of ending)."""
    msg = probe.wait_for_message(SkillFeedback, FEEDBACK, timeout=10.0)
    assert msg is not None, f"no SkillFeedback on {FEEDBACK}"
    assert msg.skill == "from_file"  # from the param file: parameters reached the node
    assert msg.state.startswith("count_") and msg.busy
    ok = probe.call(SetThreshold, "/lab/set_threshold",
                    SetThreshold.Request(name="contact_v", value=0.5))
    assert ok is not None and ok.success and ok.message == "stored contact_v=0.5"
    bad = probe.call(SetThreshold, "/lab/set_threshold",
                     SetThreshold.Request(name="contact_v", value=math.nan))
    assert bad is not None and not bad.success and "not finite" in bad.message


def wait_for_line(get_lines, needle: str, timeout: float = 10.0) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for line in get_lines():
            if needle in line:
                return line
        time.sleep(0.05)
    raise AssertionError(f"no line containing {needle!r} in: {get_lines()}")


def assert_all_gone(pids: list[int]) -> None:
    alive = [p for p in pids if psutil.pid_exists(p)
             and psutil.Process(p).status() != psutil.STATUS_ZOMBIE]
    assert not alive, f"processes still alive: {alive}"


def loopback_only(pid: int) -> list[str]:
    """Addresses a process bound that are neither loopback nor a multicast group."""
    bad = []
    for conn in psutil.Process(pid).net_connections(kind="inet"):
        ip = conn.laddr.ip
        if not (ip.startswith("127.") or ip == "::1" or 224 <= int(ip.split(".")[0]) <= 239):
            bad.append(ip)
    return bad


def test_process_mode_exchanges_custom_message_and_service(start_graph, ros_probe, tmp_path):
    out, err = Sink(), Sink()
    graph = talker_listener(tmp_path, "nodes_for_tests:Talker", "nodes_for_tests:listener_main")
    running = start_graph(graph, stdout=out, stderr=err)
    running.wait_ready(timeout=20.0)
    pids = running.pids()
    assert set(pids) == {"lab/talker", "lab/listener"} and len(set(pids.values())) == 2
    exchange(ros_probe)
    # the listener heard the talker and called its service with its inline parameters
    wait_for_line(out.lines, "[lab/listener] set_threshold response success=True "
                  "message=stored piezo_v=0.75")
    wait_for_line(out.lines, "[lab/listener] heard skill=from_file")
    wait_for_line(err.lines, "[lab/talker] [INFO]")  # rclpy logs go to stderr, prefixed too
    for pid in pids.values():
        assert loopback_only(pid) == [], "DDS bound a non-loopback address"
    assert running.stop() == 0
    assert_all_gone(running.all_pids())
    assert all(c.exits and c.exits[-1] == 0 for c in running.children), [
        (c.label, c.exits) for c in running.children]  # stopped cleanly by SIGINT


def test_composed_mode_runs_both_nodes_in_one_process(start_graph, ros_probe, tmp_path):
    out, err = Sink(), Sink()
    graph = talker_listener(tmp_path, "nodes_for_tests:Talker", "nodes_for_tests:listener_main")
    running = start_graph(graph, composed=True, stdout=out, stderr=err)
    running.wait_ready(timeout=20.0)
    assert list(running.pids()) == ["composed"]
    pid = running.pids()["composed"]
    assert psutil.Process(pid).children() == []  # both nodes live in that one process
    exchange(ros_probe)
    wait_for_line(out.lines, "[composed] set_threshold response success=True "
                  "message=stored piezo_v=0.75")
    wait_for_line(err.lines, "[composed] [INFO]")
    wait_for_line(err.lines, "[lab.talker]: talker up as /lab/talker")  # rclpy logger name
    assert running.stop() == 0
    assert_all_gone(running.all_pids())
    assert running.children[0].exits == [0]  # SIGINT ended the shared executor cleanly


def test_stop_escalates_to_sigkill_for_a_node_ignoring_sigint_and_sigterm(start_graph):
    out = Sink()
    graph = GraphSpec(nodes=(NodeSpec("stubborn", "nodes_for_tests:stubborn_main"),))
    running = start_graph(graph, stdout=out, stderr=Sink(), sigint_grace=0.3,
                          sigterm_grace=0.3)
    wait_for_line(out.lines, "[stubborn] stubborn: ignoring SIGINT and SIGTERM")
    assert running.stop() == 0  # not required-node failure: we asked it to stop
    assert running.children[0].exits == [-signal.SIGKILL]
    assert_all_gone(running.all_pids())


def test_missing_executable_is_a_config_error(start_graph):
    graph = GraphSpec(nodes=(NodeSpec("ghost", "no_such_grasp_executable"),))
    with pytest.raises(ConfigError, match="no_such_grasp_executable"):
        start_graph(graph)


def test_composed_mode_rejects_a_plain_function_entry(start_graph):
    graph = GraphSpec(nodes=(NodeSpec("crasher", "nodes_for_tests:crashing_main"),))
    running = start_graph(graph, composed=True, stdout=Sink(), stderr=Sink())
    with pytest.raises(NodeDiedError) as info:
        running.wait_ready(timeout=20.0)
    assert info.value.returncode == 2 and "not composable" in str(info.value)


def test_readiness_timeout_names_what_is_missing(start_graph):
    graph = GraphSpec(nodes=(
        NodeSpec("talker", "nodes_for_tests:Talker", wait_topics=("feedback", "/never/there"),
                 wait_services=("no_such_service",)),
    ))
    running = start_graph(graph, stdout=Sink(), stderr=Sink())
    with pytest.raises(ReadinessTimeoutError) as info:
        running.wait_ready(timeout=4.0)
    text = str(info.value)
    assert "/never/there" in text and "/no_such_service" in text and "talker" in text
    assert "/feedback" not in text.replace("/never/there", "")  # present items not listed


def test_readiness_waits_for_an_advancing_tick_not_a_visible_topic(start_graph):
    """`wait_for: advancing` (config/graph.yaml's executor): a tick topic that is visible and
    delivers, but holds one tick (a lockstep loop that has not gone round), is not ready."""
    held = GraphSpec(nodes=(NodeSpec("ticker", "nodes_for_tests:Ticker", parameters={"step": 0},
                                     wait_topics=("sim/tick",), wait_advancing=("sim/tick",)),))
    running = start_graph(held, stdout=Sink(), stderr=Sink())
    with pytest.raises(ReadinessTimeoutError) as info:
        running.wait_ready(timeout=4.0)
    assert "advancing tick(s) on /sim/tick" in str(info.value)
    running.stop()
    moving = GraphSpec(nodes=(NodeSpec("ticker", "nodes_for_tests:Ticker",
                                       wait_advancing=("sim/tick",)),))
    start_graph(moving, stdout=Sink(), stderr=Sink()).wait_ready(timeout=20.0)


def test_node_dying_at_start_is_reported_without_waiting_for_timeout(start_graph):
    graph = GraphSpec(nodes=(NodeSpec("crasher", "nodes_for_tests:crashing_main"),))
    running = start_graph(graph, stdout=Sink(), stderr=Sink())
    t0 = time.monotonic()
    with pytest.raises(NodeDiedError) as info:
        running.wait_ready(timeout=30.0)
    assert info.value.node == "crasher" and info.value.returncode == 3
    assert "crashing_main: giving up" in str(info.value)
    assert time.monotonic() - t0 < 30.0


def test_respawn_then_required_death_stops_everything(start_graph, tmp_path):
    err = Sink()
    graph = GraphSpec(nodes=(
        NodeSpec("talker", "nodes_for_tests:talker_main", wait_topics=("feedback",)),
        NodeSpec("listener", "nodes_for_tests:Listener", required=False, respawn=True,
                 respawn_delay=0.2),
    ))
    running = start_graph(graph, stdout=Sink(), stderr=err)
    running.wait_ready(timeout=20.0)
    first = running.pids()["listener"]
    os.kill(first, signal.SIGKILL)
    deadline = time.monotonic() + 15.0
    while running.pids().get("listener", first) == first and time.monotonic() < deadline:
        time.sleep(0.05)
    assert running.pids().get("listener", first) != first, "listener was not respawned"
    running.wait_ready(timeout=20.0)
    assert running.wait(timeout=0.5) is None  # a non-required death does not stop the graph
    os.kill(running.pids()["talker"], signal.SIGKILL)
    assert running.wait(timeout=20.0) == 1
    assert running.failure is not None and running.failure.node == "talker"
    assert running.failure.returncode == -signal.SIGKILL
    wait_for_line(err.lines, "required node 'talker' died with exit code -9 (SIGKILL)")
    assert len(running.all_pids()) == 3
    assert_all_gone(running.all_pids())


class CliLauncher:
    """`python -m grasp_nodes.launch GRAPH.yaml` in a subprocess, its output collected."""

    def __init__(self, domain_id: int, tmp_path: Path) -> None:
        graph_file = tmp_path / "graph.yaml"
        graph_file.write_text(textwrap.dedent(f"""\
            domain_id: {domain_id}
            env: {{PYTHONPATH: "{TEST_DIR}"}}
            nodes:
              - name: talker
                entry: nodes_for_tests:Talker
                wait_for: {{topics: [feedback], services: [set_threshold]}}
              - name: listener
                entry: nodes_for_tests:listener_main
        """))
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "grasp_nodes.launch", str(graph_file), "--ready-timeout",
             "20"], cwd=ROOT, env=child_env(domain_id), stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, text=True,
        )
        self.seen: list[str] = []
        self._lines: queue.Queue = queue.Queue()
        for stream in (self.proc.stdout, self.proc.stderr):
            threading.Thread(target=self._pump, args=(stream,), daemon=True).start()

    def _pump(self, stream) -> None:
        for line in iter(stream.readline, ""):
            self._lines.put(line.rstrip("\n"))

    def wait_ready(self, timeout: float = 30.0) -> list[psutil.Process]:
        """Wait for '[launch] graph ready'; the launcher's two node processes."""
        deadline = time.monotonic() + timeout
        while "[launch] graph ready" not in self.seen and time.monotonic() < deadline:
            try:
                self.seen.append(self._lines.get(timeout=0.5))
            except queue.Empty:
                assert self.proc.poll() is None, f"launcher exited early: {self.seen}"
        assert "[launch] graph ready" in self.seen, self.seen
        children = psutil.Process(self.proc.pid).children(recursive=True)
        assert len(children) == 2, [p.cmdline() for p in children]
        return children

    def finish(self, timeout: float = 30.0) -> int:
        try:
            code = self.proc.wait(timeout=timeout)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
                self.proc.wait()
        time.sleep(0.2)  # let the pumps read the last lines
        while not self._lines.empty():
            self.seen.append(self._lines.get())
        return code

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


@pytest.fixture
def cli_launcher(ros_domain, tmp_path):
    launcher = CliLauncher(ros_domain, tmp_path)
    yield launcher
    launcher.kill()


def test_run_cli_exits_nonzero_naming_the_dead_required_node(cli_launcher):
    children = cli_launcher.wait_ready()
    talker = [p for p in children if "nodes_for_tests:Talker" in p.cmdline()]
    assert len(talker) == 1
    talker[0].kill()
    assert cli_launcher.finish() == 1
    assert any("required node 'talker' died with exit code -9 (SIGKILL)" in s
               for s in cli_launcher.seen), cli_launcher.seen
    assert_all_gone([p.pid for p in children])


def test_run_cli_ctrl_c_stops_every_node_and_exits_zero(cli_launcher):
    children = cli_launcher.wait_ready()
    cli_launcher.proc.send_signal(signal.SIGINT)  # what Ctrl-C delivers to the launcher
    assert cli_launcher.finish() == 0, cli_launcher.seen
    assert_all_gone([p.pid for p in children])
    assert not any("died" in s for s in cli_launcher.seen), cli_launcher.seen


KILLED_LAUNCHER_STOP_S = 30.0


def test_killed_launcher_takes_its_nodes_with_it(cli_launcher):
    children = cli_launcher.wait_ready()
    cli_launcher.proc.kill()  # no handler, no atexit: only PR_SET_PDEATHSIG is left
    cli_launcher.finish()
    # the bound is the nodes' own stop (SIGTERM from PR_SET_PDEATHSIG -> drain, destroy,
    # rclpy.shutdown, interpreter exit): 10 s once ran out on a clean-clone CI run at load ~6
    _, alive = psutil.wait_procs(children, timeout=KILLED_LAUNCHER_STOP_S)
    survivors = [(p.cmdline()[-6:], p.status(), p.num_threads()) for p in alive]
    where = launch_fixtures.stacks([p.pid for p in alive]) if alive else ""
    for proc in alive:
        proc.kill()
    assert alive == [], f"{survivors}\n{where}"  # rare (once in session 17's CI runs): why


SCRIPT = """\
import sys, time
from grasp_nodes.launch import GraphSpec, NodeSpec, launch
graph = GraphSpec(nodes=(NodeSpec("talker", "nodes_for_tests:Talker",
                                  wait_topics=("feedback",)),), env={"PYTHONPATH": sys.argv[1]})
running = launch(graph)  # deliberately no `with`: atexit / the SIGTERM handler must clean up
running.wait_ready(20.0)
print("READY", running.pids()["talker"], flush=True)
if sys.argv[2] == "sleep":
    time.sleep(60)
"""


@pytest.mark.parametrize("ending", ["exit", "sigterm"])
def test_launching_script_exit_or_sigterm_stops_its_nodes(ros_domain, tmp_path, ending):
    script = tmp_path / "script.py"
    script.write_text(SCRIPT)
    proc = subprocess.Popen(
        [sys.executable, str(script), str(TEST_DIR), "sleep" if ending == "sigterm" else "end"],
        cwd=ROOT, env=child_env(ros_domain), stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
        text=True,
    )
    try:
        line = proc.stdout.readline()
        assert line.startswith("READY"), line
        talker = psutil.Process(int(line.split()[1]))
        if ending == "sigterm":
            proc.send_signal(signal.SIGTERM)
        code = proc.wait(timeout=20.0)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert code == (128 + signal.SIGTERM if ending == "sigterm" else 0)
    # gone already when the script has exited: stopped and reaped by it, not by PDEATHSIG later
    assert not talker.is_running()


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("nodes: [{name: a, entry: m:f}]\nextra: 1\n", "unknown key(s) extra"),
        ("nodes: [{name: a, entry: m:f, colour: red}]\n", "unknown key(s) colour"),
        ("nodes: [{name: a}]\n", "'entry' is required"),
        ("nodes: [{name: 'a b', entry: m:f}]\n", "not a valid ROS name"),
        ("nodes: [{name: a, entry: 'm:f:g'}]\n", "is not 'package.module"),
        ("nodes: [{name: a, entry: m:f}, {name: a, entry: m:g}]\n", "appears twice"),
        ("domain_id: 300\nnodes: [{name: a, entry: m:f}]\n", "domain_id"),
        ("domain_id: true\nnodes: [{name: a, entry: m:f}]\n", "domain_id"),
        ("nodes: [{name: a, entry: m:f, wait_for: {topic: [x]}}]\n", "unknown key(s) topic"),
        ("nodes: [{name: a, entry: m:f, wait_for: {topics: x}}]\n", "must be a list"),
        ("nodes: [{name: a, entry: m:f, wait_for: {advancing: x}}]\n", "must be a list"),
        ("nodes: [{name: a, entry: m:f, wait_for: {advancing: ['a b']}}]\n", "advancing"),
        ("nodes: [{name: a, entry: m:f, parameters: [missing.yaml]}]\n", "does not exist"),
        ("nodes: [{name: a, entry: m:f, parameters: {k: [1, a]}}]\n", "one scalar type"),
        ("nodes: [{name: a, entry: m:f, respawn_delay: -1}]\n", "respawn_delay"),
        ("nodes: [{name: a, entry: m:f, required: 'yes'}]\n", "required/respawn"),
        ("nodes: [{name: a, entry: m:f, namespace: '/1x'}]\n", "namespace"),
        ("nodes: [{name: a, entry: m:f, remaps: {a: 'b c'}}]\n", "remap"),
        ("nodes: []\n", "non-empty list"),
        ("nodes: [{name: a, entry: m:f}\n", "not valid YAML"),
        ("- just\n- a list\n", "must be a mapping"),
    ],
)
def test_malformed_graph_yaml_raises_config_error(tmp_path, text, needle):
    path = tmp_path / "graph.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_graph(path)
    assert needle in str(info.value) and str(path) in str(info.value)


class _Recorded:
    """Stand-in for a launch / launch_ros action class (not installable here): keeps its
    arguments so the test can read what the launch file asked for."""

    def __init__(self, *args, **kwargs) -> None:
        self.args, self.kwargs = args, kwargs


class _LaunchConfiguration(_Recorded):
    def perform(self, context) -> str:
        return context.launch_configurations[self.args[0]]


def _stub_launch_modules(monkeypatch) -> None:
    """Just enough of launch, launch_ros and ament_index_python for the launch file to run:
    every action class records its arguments; the package share directory is the checkout
    (its layout is the install's: config/graph.yaml, config/<node>.yaml)."""
    names = {
        "launch": ["LaunchDescription"],
        "launch.actions": ["DeclareLaunchArgument", "EmitEvent", "OpaqueFunction",
                           "RegisterEventHandler"],
        "launch.event_handlers": ["OnProcessExit"],
        "launch.events": ["Shutdown"],
        "launch_ros": [],
        "launch_ros.actions": ["Node"],
        "launch_ros.parameter_descriptions": ["ParameterValue"],
    }
    for module, classes in names.items():
        mod = types.ModuleType(module)
        for cls in classes:
            setattr(mod, cls, type(cls, (_Recorded,), {}))
        monkeypatch.setitem(sys.modules, module, mod)
    subs = types.ModuleType("launch.substitutions")
    subs.LaunchConfiguration = _LaunchConfiguration
    monkeypatch.setitem(sys.modules, "launch.substitutions", subs)
    ament = types.ModuleType("ament_index_python")
    packages = types.ModuleType("ament_index_python.packages")
    packages.get_package_share_directory = lambda name: str(ROOT)
    monkeypatch.setitem(sys.modules, "ament_index_python", ament)
    monkeypatch.setitem(sys.modules, "ament_index_python.packages", packages)


def _launch_ros_nodes(monkeypatch, values: dict[str, str]) -> tuple[list, list]:
    """(declared arguments, Node actions) of launch/grasp_graph.launch.py for `values`
    (`ros2 launch ... name:=value`; the rest at the declared defaults)."""
    _stub_launch_modules(monkeypatch)
    spec = importlib.util.spec_from_file_location(
        "grasp_graph_launch", ROOT / "launch" / "grasp_graph.launch.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    (actions,) = description.args
    declared = [a for a in actions if type(a).__name__ == "DeclareLaunchArgument"]
    (opaque,) = [a for a in actions if type(a).__name__ == "OpaqueFunction"]
    config = {a.args[0]: a.kwargs["default_value"] for a in declared}
    config.update(values)
    context = types.SimpleNamespace(launch_configurations=config)
    launched = opaque.kwargs["function"](context)
    nodes = [a for a in launched if type(a).__name__ == "Node"]
    handlers = [a for a in launched if type(a).__name__ == "RegisterEventHandler"]
    assert len(handlers) == sum(1 for n in nodes if n.kwargs["name"] not in
                                ("viz_bridge", "contact_markers", "bag_recorder"))
    # required -> shutdown
    return declared, nodes


def _section_applies(key: str, fqn: str) -> bool:
    """A ROS params file section key that matches node `fqn` (rcl's wildcards)."""
    pattern = re.escape(key if key.startswith("/") else "/" + key)
    pattern = pattern.replace(r"/\*\*", "(/[^/]+)*").replace(r"\*", "[^/]+")
    return re.fullmatch(pattern, fqn) is not None


def _flatten(params: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in params.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _given(value):
    """A launch file's dict value as the node gets it: ParameterValue(text, value_type=str)
    stays that text; launch_ros reads a plain value of a dict as YAML (launch_ros#410), so a
    plain string there must be one YAML keeps a string."""
    if type(value).__name__ == "ParameterValue":
        assert value.kwargs == {"value_type": str} and isinstance(value.args[0], str)
        return value.args[0]
    assert not isinstance(value, str) or isinstance(yaml.safe_load(value or "''"), str), value
    return value


def _effective(fqn: str, sources: list) -> dict:
    """The parameters a node ends up with: params files (path) and dicts, later wins."""
    out: dict = {}
    for source in sources:
        if isinstance(source, dict):
            out.update({k: _given(v) for k, v in _flatten(source).items()})
            continue
        for key, section in (yaml.safe_load(Path(source).read_text()) or {}).items():
            if _section_applies(key, fqn):
                out.update(_flatten(section["ros__parameters"]))
    return out


def _grasp_launch_parameters(node, tmp_path: Path) -> dict:
    """What `grasp launch` passes a node: the --params-file list of its command line."""
    args = ros_args(node, write_inline_params(node, tmp_path))
    files = [args[i + 1] for i, a in enumerate(args) if a == "--params-file"]
    return _effective(node.fqn, files)


@pytest.mark.parametrize("values", [{}, {"hand": "sdm", "object": "pvc_tube",
                                         "mount": "fixed", "pacing": "realtime",
                                         "use_sim_time": "true", "namespace": "left"},
                                    {"namespace": "yes", "object": "on"}])  # YAML bools
def test_launch_ros_file_and_graph_yaml_start_the_same_nodes_and_parameters(
        monkeypatch, tmp_path, values):
    graph = load_graph(ROOT / "config" / "graph.yaml", arguments=values)
    declared, nodes = _launch_ros_nodes(monkeypatch, values)
    assert {a.args[0] for a in declared} == {"hand", "object", "mount", "pacing",
                                            "use_sim_time", "namespace", "record", "viz"}
    assert {a.args[0]: a.kwargs.get("choices") for a in declared}["hand"] == [
        "ihy", "sdm", "test_finger", "ihy_stiff", "sdm_stiff", "test_finger_stiff"]
    assert [n.kwargs["name"] for n in nodes] == [n.name for n in graph.nodes] == [
        "sim_bridge", "contact_detector", "space_sweeper", "skill_executor"]
    for launched, node in zip(nodes, graph.nodes, strict=True):
        kw = launched.kwargs
        assert kw["package"] == "grasp_nodes" and kw["executable"] == node.name
        assert kw.get("namespace", "") == node.namespace and dict(kw["remappings"]) == node.remaps
        ns = values.get("namespace", "")
        assert node.namespace == (f"/{ns}" if ns else "")  # namespace:= reaches every node
        ros2_launch = _effective(f"{node.namespace}/{kw['name']}", kw["parameters"])
        grasp_launch = _grasp_launch_parameters(node, tmp_path)
        assert ros2_launch == grasp_launch, node.name  # every parameter and value, not names
        assert len(grasp_launch) >= 2
        assert grasp_launch["hand"] == values.get("hand", "ihy")
        assert grasp_launch["frame_prefix"] == ns  # the nodes make it 'left/'
        assert len(grasp_launch) > 6, node.name  # its config file applied in the namespace too
        assert grasp_launch["use_sim_time"] is (values.get("use_sim_time") == "true")
    sim = _grasp_launch_parameters(graph.node("sim_bridge"), tmp_path)
    assert (sim["object"], sim["mount"], sim["pacing"]) == (
        values.get("object", "allen_wrench"), values.get("mount", "free"),
        values.get("pacing", "lockstep"))
    assert len(sim) > 10  # sim_bridge.yaml's parameters came along too


@pytest.mark.parametrize(("namespace", "sim_time"), [("", "false"), ("right", "true")])
def test_launch_ros_viz_and_record_arguments_add_their_nodes(monkeypatch, tmp_path, namespace,
                                                            sim_time):
    _, nodes = _launch_ros_nodes(monkeypatch, {"viz": "true", "record": str(tmp_path / "b"),
                                               "namespace": namespace,
                                               "use_sim_time": sim_time})
    extra = {n.kwargs["name"]: n.kwargs for n in nodes[4:]}
    assert set(extra) == {"viz_bridge", "contact_markers", "bag_recorder"}
    (viz,) = extra["viz_bridge"]["parameters"]
    on_sim_time = sim_time == "true"  # on the graph's clock, as every graph node
    assert {k: _given(v) for k, v in viz.items()} == {"host": "127.0.0.1", "port": 8765,
                                                      "use_sim_time": on_sim_time}
    markers = extra["contact_markers"]["parameters"]
    assert markers[0].endswith("contact_markers.yaml")
    assert {k: _given(v) for k, v in markers[1].items()} == {
        "hand": "ihy", "frame_prefix": namespace, "use_sim_time": on_sim_time}
    assert extra["bag_recorder"]["arguments"] == ["-o", str(tmp_path / "b")]
    for kw in extra.values():  # beside the graph's nodes, in its namespace
        assert kw.get("namespace", "") == (f"/{namespace}" if namespace else "")


@pytest.mark.parametrize(
    ("items", "needle"),
    [
        (["foo:=1"], "unknown launch argument(s) foo"),
        (["hand:=robot"], "hand:='robot' is not one of ihy, sdm"),
        (["mount:=glued"], "mount:='glued' is not one of free, fixed"),
        (["viz:=maybe"], "viz:='maybe' is not one of true, false"),
        (["object:=banana"], "unknown object 'banana'"),
        (["object:=box:x=-1"], "box:x=-1"),
        (["hand:=sdm", "hand:=ihy"], "hand given twice"),
        (["namespace:=1x"], "is not a valid ROS name"),
        (["namespace:=1"], "launch argument namespace:='1'"),  # YAML would make it an int
        ([":=x"], "is not name:=value"),
        (["a.yaml", "b.yaml"], "one graph file at most"),
    ],
)
def test_grasp_launch_refuses_bad_arguments_with_exit_2(items, needle):
    proc = subprocess.run([sys.executable, "-m", "grasp_nodes.cli.main", "launch", *items],
                          cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and needle in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.unit
@pytest.mark.parametrize("namespace", ["yes", "on", "no", "off", "true", "null", "y"])
def test_a_namespace_argument_stays_a_name_whatever_yaml_makes_of_it(namespace):
    """`namespace:=yes` is the namespace /yes with frame_prefix 'yes' (YAML 1.1 would type
    the text as the bool true, which no frame_prefix parameter takes); names too."""
    graph = load_graph(ROOT / "config" / "graph.yaml",
                       arguments={"namespace": namespace, "object": namespace})
    for node in graph.nodes:
        assert node.namespace == f"/{namespace}"
        assert node.parameters["frame_prefix"] == namespace, node.name
    assert graph.node("sim_bridge").parameters["object"] == namespace
    assert graph.node("sim_bridge").parameters["use_sim_time"] is False  # a flag stays typed


@pytest.mark.unit
@pytest.mark.parametrize("namespace", ["1", "1x", "a b", "left/2", "a-b", "ü"])
def test_a_namespace_argument_that_is_no_ros_namespace_is_refused(namespace):
    with pytest.raises(ConfigError) as info:
        load_graph(ROOT / "config" / "graph.yaml", arguments={"namespace": namespace})
    assert f"launch argument namespace:={namespace!r}" in str(info.value)
    assert "is not a valid ROS namespace" in str(info.value)


@pytest.mark.integration
def test_a_yaml_looking_namespace_starts_its_node_with_a_string_frame_prefix(start_graph,
                                                                             ros_probe):
    """graph.yaml's contact_detector with namespace:=yes starts as /yes/contact_detector and
    runs frame_prefix 'yes' (with the bool true it got before, it died at its start: a str
    parameter)."""
    from rcl_interfaces.msg import ParameterType
    from rcl_interfaces.srv import GetParameters

    graph = load_graph(ROOT / "config" / "graph.yaml", arguments={"namespace": "yes"})
    running = start_graph(GraphSpec(nodes=(graph.node("contact_detector"),)))
    running.wait_ready(timeout=60)
    answer = ros_probe.call(GetParameters, "/yes/contact_detector/get_parameters",
                            GetParameters.Request(names=["frame_prefix"]), 30.0)
    assert answer is not None, "no /yes/contact_detector"
    (prefix,) = answer.values
    assert (prefix.type, prefix.string_value) == (ParameterType.PARAMETER_STRING, "yes")


@pytest.mark.unit
def test_an_argument_type_is_declared_and_round_trips():
    with pytest.raises(ConfigError, match="type 'int' is not one of auto, string, namespace"):
        graph_from_dict({"arguments": {"n": {"default": "1", "type": "int"}},
                         "nodes": [{"name": "a", "entry": "m:f"}]}, check_files=False)
    graph = graph_from_dict({"arguments": {"n": {"default": "1", "type": "string"},
                                           "m": {"default": "1"}},
                             "nodes": [{"name": "a", "entry": "m:f",
                                        "parameters": [{"n": "$(var n)", "m": "$(var m)"}]}]},
                            check_files=False)
    assert graph.nodes[0].parameters == {"n": "1", "m": 1}  # string kept; auto as -p types it
    assert graph_from_dict(graph.to_dict(), check_files=False) == graph


def test_grasp_launch_namespace_argument_puts_every_node_and_its_frames_in_it():
    from grasp_nodes.cli.graph_cli import launch_request

    graph, _, _ = launch_request(["namespace:=left", "viz:=true"])
    assert [n.fqn for n in graph.nodes] == ["/left/sim_bridge", "/left/contact_detector",
                                            "/left/space_sweeper", "/left/skill_executor",
                                            "/left/viz_bridge", "/left/contact_markers"]
    assert graph.node("/left/contact_markers").parameters["frame_prefix"] == "left"
    sim = graph.node("/left/sim_bridge")
    assert sim.parameters["frame_prefix"] == "left"
    assert [sim.resolve(t) for t in sim.wait_topics] == [
        "/left/sim/tick", "/clock", "/left/hand/piezo", "/left/hand/taxels"]  # /clock: global
    default, _, _ = launch_request([])
    assert [n.fqn for n in default.nodes] == ["/sim_bridge", "/contact_detector",
                                              "/space_sweeper", "/skill_executor"]
    assert default.node("sim_bridge").parameters["frame_prefix"] == ""


def test_grasp_launch_arguments_reach_the_graph_like_the_launch_ros_ones():
    from grasp_nodes.cli.graph_cli import launch_request

    graph, record, viz = launch_request(["hand:=sdm", "object:=pvc_tube", "record:=/tmp/x",
                                         "viz:=true"])
    assert {n.name: n.parameters["hand"] for n in graph.nodes if n.name != "viz_bridge"} == \
        dict.fromkeys(["sim_bridge", "contact_detector", "space_sweeper", "skill_executor",
                       "contact_markers"], "sdm")
    assert graph.node("sim_bridge").parameters["object"] == "pvc_tube"
    assert (record, viz, [n.name for n in graph.nodes[-2:]]) == (
        "/tmp/x", 8765, ["viz_bridge", "contact_markers"])
    assert graph.argument_values["hand"] == "sdm"
    timed, _, _ = launch_request(["use_sim_time:=true", "viz:=true"])  # every node, viz too
    assert {n.name: n.parameters["use_sim_time"] for n in timed.nodes} == dict.fromkeys(
        ["sim_bridge", "contact_detector", "space_sweeper", "skill_executor", "viz_bridge",
         "contact_markers"], True)
    default = load_graph(ROOT / "config" / "graph.yaml", check_files=False)
    assert graph_from_dict(default.to_dict(), check_files=False) == default  # round trip


def test_child_env_gives_children_of_a_bootstrapped_python_a_working_ros(ros_domain):
    script = "import rclpy; rclpy.init(); n = rclpy.create_node('envcheck'); print('ok')"
    dropped = {"LD_LIBRARY_PATH", *PROFILE_VARS}
    inherited = {k: v for k, v in os.environ.items() if k not in dropped}
    inherited[BOOTSTRAP_GUARD] = "1"  # what a child of a bootstrapped parent inherits
    raw = subprocess.run([sys.executable, "-c", script], env=inherited, capture_output=True,
                         text=True, timeout=30)
    assert raw.returncode != 0  # the inherited guard alone leaves rclpy without its libraries
    env = child_env(ros_domain, base=inherited)
    assert env["ROS_DOMAIN_ID"] == str(ros_domain) and BOOTSTRAP_GUARD not in env
    assert all(env[v] == str(default_profile()) for v in PROFILE_VARS)
    fixed = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                           text=True, timeout=30)
    assert fixed.returncode == 0 and fixed.stdout.strip() == "ok", fixed.stderr[-500:]
    user = child_env(ros_domain, base={**inherited, PROFILE_VARS[0]: "/robot/net.xml"})
    assert all(user[v] == "/robot/net.xml" for v in PROFILE_VARS)  # user's choice kept
