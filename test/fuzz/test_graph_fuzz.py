"""Property-based fuzz of the default graph (issue #16): hostile requests for every service
the graph's nodes offer, hostile messages on every topic they subscribe to, hostile parameter
updates. One graph (config/graph.yaml, own ROS domain) serves the whole module.

Each example asserts: the call is answered within its bound, every node process is still
alive, and the next good request succeeds (the same service with a well-formed request, or,
for topics and services without one, every node answering a parameter read). At the end no
node has logged a traceback.

Profiles (environment variable GRASP_FUZZ_PROFILE): `ci` (default: bounded examples, fixed
seed, ~1-2 min in `make test`) and `long` (random seed, many more examples: `make bench`,
bench/bench_fuzz.py). GRASP_FUZZ_LOG=FILE keeps the graph's output; GRASP_FUZZ_SKIP=a,b
leaves services out (to explore past a finding that is not fixed yet).

Skill services block while a skill runs, so every fuzzed RunSkill request carries at least one
defect that the executor must refuse before starting a skill.
"""

from __future__ import annotations

import dataclasses
import importlib
import io
import math
import os
import threading
import time
from pathlib import Path

import launch_fixtures
import psutil
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import (
    GetParameters,
    ListParameters,
    SetParameters,
    SetParametersAtomically,
)
from rclpy.qos import QoSProfile, ReliabilityPolicy

from fuzz.ros_strategies import (
    PATH_ODDITIES,
    YAML_ODDITIES,
    hostile_floats,
    hostile_text,
    messages,
    object_specs,
)
from grasp_nodes.core.skills import SKILLS
from grasp_nodes.launch import launch, load_graph

pytestmark = pytest.mark.integration
ros_domain = launch_fixtures.ros_domain

ROOT = Path(__file__).resolve().parents[2]
NODES = ("sim_bridge", "contact_detector", "space_sweeper", "skill_executor")
# nodes with services: the skill executor's blocking services live on a node of their own
# (runtime.BlockingServiceHost), which has no parameters
SERVICE_HOSTS = {"skill_executor_services": "skill_executor"}  # host node -> its owner
SERVICE_NODES = (*NODES, *SERVICE_HOSTS)
PROFILE = os.environ.get("GRASP_FUZZ_PROFILE", "ci")
EXAMPLES = {"ci": {"services": 70, "topics": 40, "parameters": 30},
            "long": {"services": 600, "topics": 400, "parameters": 200}}[PROFILE]
# No shrinking: every example costs live calls and the graph's state moves on, so the first
# failing example is reported as found (with its draws) instead of minimised for minutes.
_PHASES = (Phase.explicit, Phase.reuse, Phase.generate)
settings.register_profile("grasp-fuzz-ci", derandomize=True, deadline=None, database=None,
                          phases=_PHASES, suppress_health_check=list(HealthCheck))
settings.register_profile("grasp-fuzz-long", derandomize=False, deadline=None, database=None,
                          phases=_PHASES, suppress_health_check=list(HealthCheck))
FUZZ = settings.get_profile(f"grasp-fuzz-{PROFILE}")
# services left out (comma-separated), to explore past a finding not fixed yet
SKIPPED = {s for s in os.environ.get("GRASP_FUZZ_SKIP", "").split(",") if s}

# Wall-time bounds for an answer: generous (a loaded 2-core machine); a missing answer, not a
# slow one, is what they catch. A scene change may wait for the skill executor's safe stop
# (sim_bridge scene_change_timeout_s, 60 s) and rebuilds pybullet; a judge may shake for 3 s.
DEFAULT_BOUND_S = 15.0
STARTUP_S = 180.0  # for every node to answer at all after launch (first-use compilation)
BOUNDS_S = {"/sim/load_scene": 90.0, "/sim/reset": 90.0, "/sim/judge": 60.0}
EXPECTED_SERVICES = {"/sim/load_scene", "/sim/reset", "/sim/judge", "/skills/cancel",
                     "/skills/surface_grasp", "/contact_detector/set_threshold",
                     "/space_sweeper/save_map", "/space_sweeper/load_map",
                     *(f"/{n}/get_parameters" for n in NODES)}
PARAMETER_SERVICES = ("describe_parameters", "get_parameters", "get_parameter_types",
                      "list_parameters", "set_parameters", "set_parameters_atomically")
NOT_FUZZED_PARAMETERS = {"use_sim_time"}  # valid either way; True stops a node's wall timers
HANDS = ["ihy", "sdm", "test_finger", "ihy_stiff", "sdm_stiff", "", "nope", "ihy_"]
CUBE_OBJ = "\n".join([f"v {x} {y} {z}" for x in (-0.5, 0.5) for y in (-0.5, 0.5)
                      for z in (-0.5, 0.5)] + ["f 1 3 4 2", "f 5 6 8 7", "f 1 2 6 5",
                                               "f 3 7 8 4", "f 1 5 7 3", "f 2 4 8 6"]) + "\n"


class LogSink(io.TextIOBase):
    """Thread-safe copy of everything the graph prints."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._parts: list[str] = []

    def write(self, text: str) -> int:
        with self._lock:
            self._parts.append(text)
        return len(text)

    def text(self) -> str:
        with self._lock:
            return "".join(self._parts)


def _dirs(root: Path) -> dict[str, Path]:
    """maps_dir and mesh_dirs for the fuzzed graph, with traps: a symlink leading out, a file
    that is not a map, a valid mesh and a mesh reached only through a symlink out."""
    maps, meshes, outside = root / "maps", root / "meshes", root / "outside"
    for d in (maps, meshes, outside):
        d.mkdir()
    (outside / "victim.npz").write_bytes(b"precious")
    (outside / "secret.obj").write_text(CUBE_OBJ)
    os.symlink(outside, maps / "escape")
    os.symlink(outside / "victim.npz", maps / "victim_link.npz")
    os.symlink(maps / "loop_b.npz", maps / "loop_a.npz")
    os.symlink(maps / "loop_a.npz", maps / "loop_b.npz")
    (maps / "notes.npz").write_text("not a map")
    (meshes / "cube.obj").write_text(CUBE_OBJ)
    os.symlink(outside / "secret.obj", meshes / "link.obj")
    return {"maps": maps, "meshes": meshes, "outside": outside}


class FuzzGraph:
    """The running graph, a probe node with cached clients/publishers, and the checks."""

    def __init__(self, running, probe, dirs: dict[str, Path], sink: LogSink) -> None:
        self.running, self.probe, self.dirs, self.sink = running, probe, dirs, sink
        self._clients: dict[str, object] = {}
        self._pubs: dict[str, object] = {}
        self.calls = self.answered = 0
        self.last_tick = 0
        from grasp_interfaces.msg import SimTick

        probe.node.create_subscription(SimTick, "/sim/tick", self._on_tick, 10)
        assert probe.spin_until(self._discovered, 60.0), "the probe does not see every node"
        self._wait_responsive(STARTUP_S)
        self.services = self._services()
        self.topics = self._topics()
        self.parameters = {n: self._parameter_names(n) for n in NODES}
        from grasp_interfaces.srv import MapFile

        saved = self.call(MapFile, "/space_sweeper/save_map", MapFile.Request(path="good.npz"))
        assert saved is not None and saved.success, saved  # what the good load_map loads
        print(f"fuzzing {len(self.services)} services: {sorted(self.services)}\n"
              f"and {len(self.topics)} topics: {sorted(self.topics)}")

    def _on_tick(self, msg) -> None:
        self.last_tick = int(msg.tick)

    def _wait_responsive(self, timeout_s: float) -> None:
        """Until every node answers a parameter read: a ready node may still be busy in its
        first callbacks (the mapper compiles its numba kernels on the first tick)."""
        deadline = time.monotonic() + timeout_s
        for node in NODES:
            while self.call(GetParameters, f"/{node}/get_parameters",
                            GetParameters.Request(names=["use_sim_time"]), 10.0) is None:
                assert time.monotonic() < deadline, f"{node} never answered\n{self.tail()}"

    def _discovered(self) -> bool:
        """Every node's services visible to the probe and unchanged for a second (DDS
        discovery announces them one by one)."""
        node = self.probe.node
        try:
            seen = frozenset(srv for name in SERVICE_NODES
                             for srv, _ in node.get_service_names_and_types_by_node(name, "/"))
        except Exception:  # NodeNameNonExistentError: a node not discovered yet
            return False
        now = time.monotonic()
        if seen != getattr(self, "_seen", None):
            self._seen, self._seen_since = seen, now
        return EXPECTED_SERVICES <= seen and now - self._seen_since > 1.0

    def _services(self) -> dict[str, type]:
        """Every service of the graph's nodes (name -> srv class), parameter services aside;
        fills `owner` (service -> node) and `kinds` (the skills count as one kind, the
        type-description services as another, so they do not crowd out the rest)."""
        out, self.owner, self.kinds = {}, {}, {}
        node = self.probe.node
        for name in SERVICE_NODES:
            for srv, types in node.get_service_names_and_types_by_node(name, "/"):
                if srv.rsplit("/", 1)[-1] in PARAMETER_SERVICES or srv in SKIPPED:
                    continue
                if "/_action/" in srv:  # the action protocol's own services (rclpy's); a
                    continue  # goal takes the RunSkill service's start path, fuzzed there
                pkg, _, cls = types[0].split("/")
                out[srv] = getattr(importlib.import_module(f"{pkg}.srv"), cls)
                self.owner[srv] = SERVICE_HOSTS.get(name, name)  # the node with parameters
                kind = ("RunSkill" if cls == "RunSkill" else "get_type_description"
                        if srv.endswith("/get_type_description") else srv)
                self.kinds.setdefault(kind, []).append(srv)
        return out

    def _topics(self) -> dict[str, type]:
        """Every topic the graph's nodes subscribe to (name -> message class)."""
        out = {}
        node = self.probe.node
        for name in NODES:
            for topic, types in node.get_subscriber_names_and_types_by_node(name, "/"):
                if topic in ("/parameter_events",):
                    continue
                pkg, _, cls = types[0].split("/")
                out[topic] = getattr(importlib.import_module(f"{pkg}.msg"), cls)
        return out

    def _parameter_names(self, node: str) -> list[str]:
        resp = self.call(ListParameters, f"/{node}/list_parameters", ListParameters.Request())
        assert resp is not None, f"{node} does not list its parameters"
        return sorted(set(resp.result.names) - NOT_FUZZED_PARAMETERS)

    # ---- calls ------------------------------------------------------------------------------
    def call(self, srv_type: type, name: str, request, bound: float | None = None):
        """The response, or None if none came within the bound."""
        bound = BOUNDS_S.get(name, DEFAULT_BOUND_S) if bound is None else bound
        client = self._clients.get(name)
        if client is None:
            client = self._clients[name] = self.probe.node.create_client(srv_type, name)
            assert self.probe.spin_until(client.service_is_ready, 30.0), f"no service {name}"
        self.calls += 1
        future = client.call_async(request)
        self.probe.spin_until(future.done, bound)
        if not future.done():
            client.remove_pending_request(future)
            return None
        self.answered += 1
        if self.calls % 500 == 0:  # progress for the long profile (pytest -s)
            print(f"[fuzz] {self.calls} calls, {self.answered} answered", flush=True)
        return future.result()

    def publish(self, topic: str, msg_type: type, msgs: list) -> None:
        pub = self._pubs.get(topic)
        if pub is None:
            qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
            pub = self._pubs[topic] = self.probe.node.create_publisher(msg_type, topic, qos)
            assert self.probe.spin_until(lambda: pub.get_subscription_count() > 0, 10.0)
        for msg in msgs:
            pub.publish(msg)
        self.probe.spin_until(lambda: False, 0.05)

    # ---- checks -----------------------------------------------------------------------------
    def assert_alive(self) -> None:
        dead = [c.label for c in self.running.children if not c.alive()]
        assert not dead, f"nodes died: {dead}\n{self.tail()}"

    def assert_nodes_answer(self, nodes: tuple[str, ...] = NODES) -> None:
        """Every node serves a parameter read: its executor is not stuck or dead."""
        for node in nodes:
            resp = self.call(GetParameters, f"/{node}/get_parameters",
                             GetParameters.Request(names=["use_sim_time"]), 20.0)
            assert resp is not None, f"{node} no longer answers\n{self.tail()}"

    def tail(self, n: int = 40) -> str:
        return "\n".join(self.sink.text().splitlines()[-n:])


@pytest.fixture(scope="module")
def graph(ros_domain, tmp_path_factory):
    dirs = _dirs(tmp_path_factory.mktemp("fuzz"))
    spec = load_graph(ROOT / "config" / "graph.yaml")
    extra = {"sim_bridge": {"mesh_dirs": [str(dirs["meshes"])]},
             "space_sweeper": {"maps_dir": str(dirs["maps"])}}
    spec = dataclasses.replace(spec, nodes=tuple(
        dataclasses.replace(n, parameters={**n.parameters, **extra.get(n.name, {})})
        for n in spec.nodes))
    sink = LogSink()
    running = launch(launch_fixtures.with_test_env(spec, ros_domain), stdout=sink,
                     stderr=sink, sigint_grace=10.0)
    probe = None
    try:
        running.wait_ready(240.0)
        probe = launch_fixtures.RosProbe(ros_domain)
        yield FuzzGraph(running, probe, dirs, sink)
    finally:
        if probe is not None:
            probe.close()
        running.stop()
        if os.environ.get("GRASP_FUZZ_LOG"):  # the graph's whole output, also after a failure
            Path(os.environ["GRASP_FUZZ_LOG"]).write_text(sink.text())
        leftovers = [pid for pid in running.all_pids() if psutil.pid_exists(pid)
                     and psutil.Process(pid).status() != psutil.STATUS_ZOMBIE]
        for pid in leftovers:
            psutil.Process(pid).kill()
        assert not leftovers, f"processes left running: {leftovers}"


# ---- good requests ---------------------------------------------------------------------------

def good_requests(graph: FuzzGraph) -> dict[str, tuple[object, object]]:
    """service -> (well-formed request, predicate on its response) for the known services."""
    from geometry_msgs.msg import Point
    from grasp_interfaces.srv import JudgeTrial, LoadScene, MapFile, SetTargetVolume, SetThreshold

    load = LoadScene.Request()
    load.scene.hand, load.scene.object.spec, load.scene.object.mount = "ihy", "allen_wrench", \
        "free"
    volume = SetTargetVolume.Request(volume_min=Point(x=-0.1, y=-0.1, z=0.0),
                                     volume_max=Point(x=0.1, y=0.1, z=0.15))
    threshold = SetThreshold.Request(name="tactile.threshold_n", value=0.04)
    out = {
        "/sim/load_scene": (load, lambda r: r.success),
        "/sim/judge": (JudgeTrial.Request(shake=False), lambda r: bool(r.outcome)),
        "/contact_detector/set_threshold": (threshold, lambda r: r.success),
        "/space_sweeper/set_target_volume": (volume, lambda r: r.success),
        "/space_sweeper/save_map": (MapFile.Request(path="good.npz"), lambda r: r.success),
        "/space_sweeper/load_map": (MapFile.Request(path="good.npz"), lambda r: r.success),
    }
    for name, srv in graph.services.items():  # the Trigger-like ones answer with a message
        if name not in out and srv.__name__ in ("Trigger", "ResetScene"):
            out[name] = (srv.Request(), lambda r: bool(r.message))
    return out


# ---- request strategies ----------------------------------------------------------------------

CATALOG = ["allen_wrench", "pvc_tube", "wood_block", "tape_roll", "water_bottle",
           "cylinder_107"]
SKILL_POISONS = ("unknown_parameter", "length_mismatch", "bad_yaml", "bad_quaternion",
                 "bad_position", "bad_estimate")
BAD_QUATERNIONS = [(0.0, 0.0, 0.0, 0.0), (math.nan, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0, 2.0),
                   (0.0, 0.0, math.inf, 1.0), (0.5, 0.0, 0.0, 0.866), (0.0, 1.0, 0.0, 0.0)]
REFUSED_YAML = ["~", ".nan", ".inf", "[1, 2", "{a: b}", "1" + "0" * 400, "1" + "0" * 250,
                "9" * 5000, "yes", "!!python/object:os.system", "[" * 2000 + "]" * 2000,
                "[" * 100 + "]" * 100, "&a [*a]", "'x", "1e999", "-1e308"]


def _mostly(valid: st.SearchStrategy, hostile: st.SearchStrategy) -> st.SearchStrategy:
    """Three draws in four valid: a request's later checks are reached too."""
    return st.one_of(valid, valid, valid, hostile)


def _points() -> st.SearchStrategy:
    """Mostly plausible points (so a request gets past its first check), sometimes hostile."""
    from geometry_msgs.msg import Point

    sane = st.floats(-0.4, 0.4)
    extreme = st.sampled_from([100.0, -100.0, 1e6, 1e-12, 0.0])
    return _mostly(st.builds(Point, x=sane, y=sane, z=st.floats(0.0, 0.3)),
                   st.one_of(st.builds(Point, x=extreme, y=extreme, z=extreme),
                             st.builds(Point, x=hostile_floats(), y=hostile_floats(),
                                       z=hostile_floats())))


def _orientations() -> st.SearchStrategy:
    from geometry_msgs.msg import Quaternion

    yaw = st.floats(-10.0, 10.0).map(lambda a: Quaternion(z=math.sin(a / 2), w=math.cos(a / 2)))
    bad = st.sampled_from(BAD_QUATERNIONS).map(lambda q: Quaternion(x=q[0], y=q[1], z=q[2],
                                                                    w=q[3]))
    return _mostly(yaw, st.one_of(bad, st.builds(Quaternion, x=hostile_floats(),
                                                 y=hostile_floats(), z=hostile_floats(),
                                                 w=hostile_floats())))


def _field_overrides(param_names: list[str]) -> dict:
    """Strategies for the fields the services parse, by field name: plausible values mixed
    with hostile ones, so requests also reach the checks behind the first one."""
    sizes = st.one_of(st.sampled_from([0.0, 0.002, 0.01, 1e-5, 1e-9, 10.0, -1.0]),
                      hostile_floats())
    return {
        "position": _points(), "orientation": _orientations(),
        "volume_min": _points(), "volume_max": _points(), "min_node_size_m": sizes,
        "arm_start": st.one_of(st.just([]), st.lists(st.floats(-0.3, 0.3), min_size=4,
                                                     max_size=4),
                               st.lists(hostile_floats(), max_size=6)),
        "spec": object_specs(CATALOG),
        "path": st.one_of(st.sampled_from(PATH_ODDITIES), hostile_text(80)),
        "hand": _mostly(st.sampled_from(["ihy", "sdm", "test_finger", "ihy_stiff", ""]),
                        st.one_of(st.sampled_from(HANDS), hostile_text())),
        "mount": _mostly(st.sampled_from(["free", "fixed", ""]),
                         st.one_of(st.just("glued"), hostile_text())),
        "arm": _mostly(st.sampled_from(["", "wam", "baxter", "ideal"]),
                       st.one_of(st.just("nope"), hostile_text())),
        "name": st.one_of(st.sampled_from(["tactile.threshold_n", "piezo.snr_threshold",
                                           "piezo.baseline_mode", "hand", ""]),
                          hostile_text()),
        "param_names": st.lists(st.one_of(st.sampled_from(param_names), hostile_text()),
                                max_size=4),
        "param_values": st.lists(st.one_of(st.sampled_from(YAML_ODDITIES), hostile_text()),
                                 max_size=4),
        "skill_outcome": st.one_of(st.sampled_from(["success", "aborted", ""]),
                                   hostile_text()),
    }


def _poisoned(req, skill: str, poison: str, data):
    """Make a RunSkill request one the executor must refuse before a skill starts."""
    if poison == "unknown_parameter":
        n = min(len(req.param_names), len(req.param_values))
        req.param_names = [*req.param_names[:n], "fuzz_no_such_parameter"]
        req.param_values = [*req.param_values[:n], "1.0"]
    elif poison == "length_mismatch":
        req.param_names = [*req.param_names, "speed"]
        req.param_values = list(req.param_values[: len(req.param_names) - 1])
    elif poison == "bad_yaml":  # a parameter the skill has, a value it must refuse
        req.param_names = [data.draw(st.sampled_from(sorted(SKILLS[skill].all_params())))]
        req.param_values = [data.draw(st.sampled_from(REFUSED_YAML))]
    elif poison == "bad_quaternion":
        req.has_target = True
        q = data.draw(st.sampled_from(BAD_QUATERNIONS))
        o = req.target.orientation
        o.x, o.y, o.z, o.w = q
    elif poison == "bad_position":
        req.has_target = True
        req.target.position.x = data.draw(st.sampled_from([math.nan, math.inf, 5.0, -1e9]))
    else:
        req.has_target, req.has_object_estimate = False, True
        req.object_estimate.centroid.x = data.draw(st.sampled_from([math.nan, math.inf]))
    return req


def _request(graph: FuzzGraph, name: str, data):
    srv = graph.services[name]
    param_names = sorted({p for cls in SKILLS.values() for p in cls.all_params()})
    req = data.draw(messages(srv.Request, _field_overrides(param_names)), label=name)
    if srv.__name__ == "RunSkill":
        poison = data.draw(st.sampled_from(SKILL_POISONS), label="poison")
        req = _poisoned(req, name.rsplit("/", 1)[-1], poison, data)
    return req


# ---- the fuzz tests --------------------------------------------------------------------------

@settings(FUZZ, max_examples=EXAMPLES["services"])
@given(data=st.data())
def test_every_service_survives_hostile_requests(graph, data):
    kind = data.draw(st.sampled_from(sorted(graph.kinds)), label="kind")
    name = data.draw(st.sampled_from(sorted(graph.kinds[kind])), label="service")
    request = _request(graph, name, data)
    response = graph.call(graph.services[name], name, request)
    assert response is not None, f"{name} did not answer within its bound\n{graph.tail()}"
    graph.assert_alive()
    good = good_requests(graph).get(name)
    if good is not None:
        request, ok = good
        response = graph.call(graph.services[name], name, request)
        assert response is not None and ok(response), \
            f"good {name} failed after that: {response}\n{graph.tail()}"
    graph.assert_nodes_answer((graph.owner[name],))


@settings(FUZZ, max_examples=EXAMPLES["topics"])
@given(data=st.data())
def test_every_subscribed_topic_survives_hostile_messages(graph, data):
    topic = data.draw(st.sampled_from(sorted(graph.topics)), label="topic")
    msg_type = graph.topics[topic]
    msgs = data.draw(st.lists(messages(msg_type), min_size=1, max_size=3), label="messages")
    if topic == "/control/command" and data.draw(st.booleans(), label="current tick"):
        for msg in msgs:  # the tick the simulator waits for: the command reaches its checks
            msg.tick = graph.last_tick
    graph.publish(topic, msg_type, msgs)
    graph.assert_alive()
    graph.assert_nodes_answer()


def _parameter_values() -> st.SearchStrategy[ParameterValue]:
    floats = hostile_floats()
    ints = st.one_of(st.sampled_from([0, -1, 1, 2**63 - 1, -2**63, 100_000]),
                     st.integers(-2**63, 2**63 - 1))
    big = st.sampled_from([0, 1, 3, 100_000])
    kinds = {
        ParameterType.PARAMETER_NOT_SET: st.just({}),
        ParameterType.PARAMETER_BOOL: st.booleans().map(lambda v: {"bool_value": v}),
        ParameterType.PARAMETER_INTEGER: ints.map(lambda v: {"integer_value": v}),
        ParameterType.PARAMETER_DOUBLE: floats.map(lambda v: {"double_value": v}),
        ParameterType.PARAMETER_STRING: st.one_of(st.sampled_from(HANDS + PATH_ODDITIES),
                                                  hostile_text()).map(
            lambda v: {"string_value": v}),
        ParameterType.PARAMETER_BYTE_ARRAY: big.map(lambda n: {"byte_array_value": [b"x"] * n}),
        ParameterType.PARAMETER_BOOL_ARRAY: big.map(lambda n: {"bool_array_value": [True] * n}),
        ParameterType.PARAMETER_INTEGER_ARRAY: st.tuples(ints, big).map(
            lambda t: {"integer_array_value": [t[0]] * t[1]}),
        ParameterType.PARAMETER_DOUBLE_ARRAY: st.tuples(floats, big).map(
            lambda t: {"double_array_value": [t[0]] * t[1]}),
        ParameterType.PARAMETER_STRING_ARRAY: st.tuples(hostile_text(), big).map(
            lambda t: {"string_array_value": [t[0]] * t[1]}),
    }
    return st.sampled_from(sorted(kinds)).flatmap(
        lambda k: kinds[k].map(lambda fields: ParameterValue(type=k, **fields)))


GOOD_PARAMETERS = {"sim_bridge": ("lockstep_resend_s", 0.5),
                   "contact_detector": ("tactile.threshold_n", 0.04),
                   "space_sweeper": ("volume_min", [-0.1, -0.1, 0.0]),
                   "skill_executor": ("contacts_timeout_s", 2.0)}


def _value(v) -> ParameterValue:
    if isinstance(v, list):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=v)
    if isinstance(v, str):
        return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=v)
    return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(v))


@settings(FUZZ, max_examples=EXAMPLES["parameters"])
@given(data=st.data())
def test_parameter_updates_are_checked_and_answered(graph, data):
    node = data.draw(st.sampled_from(NODES), label="node")
    names = st.one_of(st.sampled_from(graph.parameters[node]), hostile_text())
    params = data.draw(st.lists(st.builds(Parameter, name=names, value=_parameter_values()),
                                min_size=1, max_size=3), label="parameters")
    atomically = data.draw(st.booleans(), label="atomically")
    service = "set_parameters_atomically" if atomically else "set_parameters"
    srv = SetParametersAtomically if atomically else SetParameters
    response = graph.call(srv, f"/{node}/{service}", srv.Request(parameters=params))
    assert response is not None, f"/{node}/{service} did not answer\n{graph.tail()}"
    graph.assert_alive()
    name, value = GOOD_PARAMETERS[node]
    good = graph.call(SetParameters, f"/{node}/set_parameters",
                      SetParameters.Request(parameters=[Parameter(name=name,
                                                                  value=_value(value))]))
    assert good is not None and good.results[0].successful, good
    graph.assert_nodes_answer()


# ---- after the fuzz ---------------------------------------------------------------------------

def test_after_the_fuzz_every_good_request_succeeds_and_nothing_escaped(graph):
    # the parameter fuzz may have switched hands: switching back is a good request too
    for node in ("contact_detector", "skill_executor"):
        resp = graph.call(SetParameters, f"/{node}/set_parameters", SetParameters.Request(
            parameters=[Parameter(name="hand", value=_value("ihy"))]))
        assert resp is not None and resp.results[0].successful, (node, resp)
    for name, (request, ok) in good_requests(graph).items():
        response = graph.call(graph.services[name], name, request)
        assert response is not None and ok(response), (name, response)
    graph.assert_alive()
    graph.assert_nodes_answer()
    outside = graph.dirs["outside"]
    assert sorted(p.name for p in outside.iterdir()) == ["secret.obj", "victim.npz"]
    assert (outside / "victim.npz").read_bytes() == b"precious"
    logs = graph.sink.text()
    escaped = [line for line in logs.splitlines()
               if "Traceback" in line or "FATAL" in line or "never retrieved" in line]
    assert not escaped, "a node logged an unexpected exception:\n" + _context(logs, escaped[0])
    print(f"fuzz profile {PROFILE}: {graph.calls} calls, {graph.answered} answered")


def _context(logs: str, line: str, n: int = 30) -> str:
    lines = logs.splitlines()
    i = lines.index(line)
    return "\n".join(lines[max(0, i - 5): i + n])


def test_after_the_fuzz_a_skill_still_runs_to_its_end(graph):
    from grasp_interfaces.srv import RunSkill

    req = RunSkill.Request(has_target=True, timeout_s=0.1)
    req.target.orientation.w = 1.0
    req.target.position.z = 0.05
    resp = graph.call(RunSkill, "/skills/surface_grasp", req, 60.0)
    assert resp is not None and resp.accepted and resp.result.outcome, resp
