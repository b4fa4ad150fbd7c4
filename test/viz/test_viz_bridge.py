"""viz_bridge (issue #15 part 1): a Foxglove WebSocket viewer on the running graph.

The graph of config/graph.yaml (i-HY over the allen wrench, lockstep) plus the viz_bridge
node; the viewer is `websockets` speaking the Foxglove WebSocket protocol (test/viz/foxglove_ws.py).
It must see the ROS channels with their ros2msg schemas (decoded here by mcap-ros2-support
from the advertised schema alone), /tf and the latched /tf_static and /robot_description among
them, per-sample plot channels of the taxel batches (one message per sample), and the server
must listen on 127.0.0.1 only.
"""

from __future__ import annotations

import dataclasses
import json
import socket
import subprocess
import sys
import time

import launch_fixtures
import psutil
import pytest
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import deserialize_message, serialize_message
from std_srvs.srv import Trigger

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.launch import NodeSpec, load_graph
from grasp_nodes.viz.server import ServerOptions
from viz.foxglove_ws import call_service, watch

ros_domain = launch_fixtures.ros_domain
start_module_graph = launch_fixtures.start_module_graph

GRAPH = launch_fixtures.TEST_DIR.parent / "config" / "graph.yaml"
WATCH_S = 12.0  # at most: the watch ends once it has what the checks need (SeenEnough)
REQUIRED_TOPICS = ("/tf", "/tf_static", "/robot_description", "/contacts", "/hand/taxels")
PLOT_BATCHES = 10  # /hand/taxels batches every plot topic has seen before the watch may end


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def call_when_served(url: str, name: str, payload: bytes, timeout_s: float = 30.0,
                     discovery_s: float = 30.0) -> tuple[str, object]:
    """`call_service` once the bridge can reach the ROS service. The bridge advertises a
    service as soon as the ROS graph lists it, and its client matches the server a moment
    later; a call in between is refused before it is sent on ("... is not being served",
    seen in a clean-clone CI run), so it changes nothing. That refusal is retried for
    `discovery_s` (discovery, like the launcher's readiness wait); any other answer, and
    the refusal after `discovery_s`, is returned as it came."""
    deadline = time.monotonic() + discovery_s
    while True:
        kind, body = call_service(url, name, payload, timeout_s=timeout_s)
        if kind != "failure" or "is not being served" not in str(body) \
                or time.monotonic() > deadline:
            return kind, body
        time.sleep(0.5)


def viz_node(port: int) -> NodeSpec:
    return NodeSpec("viz_bridge", "grasp_nodes.nodes.viz_bridge_node:main",
                    parameters={"port": port}, required=True)


@pytest.fixture(scope="module")
def viz_graph(start_module_graph) -> tuple:
    """One default graph plus the viz_bridge for both viewer tests (the first only watches and
    makes calls that run nothing; the second runs a skill): (running graph, bridge URL)."""
    port = free_port()
    graph = load_graph(GRAPH)
    graph = dataclasses.replace(graph, nodes=(*graph.nodes, viz_node(port)))
    running = start_module_graph(graph)
    running.wait_ready(240)
    time.sleep(2.0)  # discovery of every topic (0.5 s period) and a few ticks
    return running, port


def decode(channel: dict, payload: bytes):
    schema = Schema(id=1, name=channel["schemaName"], encoding=channel["schemaEncoding"],
                    data=channel["schema"].encode())
    return DecoderFactory().decoder_for("cdr", schema)(payload)


@pytest.mark.unit
@pytest.mark.parametrize("kwargs, words", [
    ({"host": "0.0.0.0"}, "not a loopback address"),
    ({"host": "no-such-host.invalid"}, "does not resolve"),
    ({"port": 70000}, "0..65535"),
    ({"port": -1}, "0..65535"),
    ({"backlog": 0}, "backlog"),
])
def test_bad_host_or_port_is_a_clear_error(kwargs, words):
    with pytest.raises(ConfigError, match=words):
        ServerOptions(**kwargs)


@pytest.mark.unit
def test_a_taken_port_is_a_clear_error():
    from grasp_nodes.viz.server import VizServer

    first = VizServer(ServerOptions(port=0))
    try:
        with pytest.raises(ConfigError, match=r"cannot listen on 127\.0\.0\.1"):
            VizServer(ServerOptions(port=first.port))
    finally:
        first.close()


@pytest.mark.integration
@pytest.mark.timeout(120)
@pytest.mark.parametrize("args, words", [
    (["--host", "0.0.0.0"], "not a loopback address"),
    (["--port", "70000"], "0..65535"),
])
def test_grasp_viz_refuses_bad_host_or_port(ros_domain, args, words):
    out = subprocess.run([sys.executable, "-m", "grasp_nodes.cli.main", "viz", *args],
                         capture_output=True, text=True, timeout=100)
    assert out.returncode == 2, out.stderr[-2000:]
    assert words in out.stderr and "Traceback" not in out.stderr, out.stderr[-2000:]


@pytest.mark.unit
def test_launch_viz_adds_a_not_required_viz_bridge():
    from grasp_nodes.cli.main import build_parser
    from grasp_nodes.cli.viz_cli import viz_node_spec

    args = build_parser().parse_args(["launch", "--viz"])
    assert args.viz == 8765
    spec = viz_node_spec(port=args.viz)
    assert spec.required is False and spec.parameters == {"host": "127.0.0.1", "port": 8765,
                                                          "use_sim_time": False}
    with pytest.raises(ConfigError, match=r"0\.\.65535"):
        viz_node_spec(port=99999)


class SeenEnough:
    """`watch(until=)`: every required topic and the skill's service seen, and every taxel
    plot topic has run for PLOT_BATCHES batches of samples (so that one message per sample is
    told from any other ratio by the check below). The graph runs idle meanwhile (its
    executor answers 10 lockstep ticks per wall s, idle_real_time_factor 0.1: ~0.3 CPU-s per
    wall s), so no longer than that."""

    def __init__(self) -> None:
        self.per_batch: int | None = None  # /hand/taxels samples per batch, decoded once

    def __call__(self, got) -> bool:
        if not all(got.counts.get(t, 0) for t in REQUIRED_TOPICS) or \
                "/skills/surface_grasp" not in got.services:
            return False
        plots = [t for t in got.channels if t.startswith("/viz/hand/taxels/")]
        if not plots:
            return False
        if self.per_batch is None:
            self.per_batch = decode(got.channels["/hand/taxels"],
                                    got.first["/hand/taxels"]).n_samples
        return all(got.counts.get(t, 0) >= PLOT_BATCHES * self.per_batch for t in plots)


# the two tests on the shared graph last: it is stopped with the module, right after them
@pytest.mark.integration
@pytest.mark.timeout(420)
def test_viewer_sees_the_graph_with_ros_schemas_and_per_sample_plots(viz_graph):
    running, port = viz_graph
    got = watch(f"ws://127.0.0.1:{port}", WATCH_S,
                r"^/(tf|tf_static|robot_description|contacts|hand/taxels|"
                r"viz/.*)$", until=SeenEnough())
    assert got.subprotocol == "foxglove.sdk.v1"  # the protocol's current name
    for topic in REQUIRED_TOPICS:
        ch = got.channels[topic]
        assert (ch["encoding"], ch["schemaEncoding"]) == ("cdr", "ros2msg"), ch
        assert got.counts.get(topic, 0) > 0, (topic, got.counts)
    tf = decode(got.channels["/tf"], got.first["/tf"])
    assert tf.transforms and all(t.header.frame_id for t in tf.transforms)
    urdf = decode(got.channels["/robot_description"], got.first["/robot_description"])
    assert "<robot" in urdf.data
    static = decode(got.channels["/tf_static"], got.first["/tf_static"])
    assert {t.child_frame_id for t in static.transforms} >= {"table", "overhead_camera"}
    contacts = decode(got.channels["/contacts"], got.first["/contacts"])
    assert len(contacts.links) > 0

    taxel_plots = [t for t in got.channels if t.startswith("/viz/hand/taxels/")]
    assert taxel_plots, sorted(got.channels)
    batches = got.counts["/hand/taxels"]
    per_batch = decode(got.channels["/hand/taxels"], got.first["/hand/taxels"]).n_samples
    for topic in taxel_plots:
        assert got.channels[topic]["encoding"] == "json"
        # one message per sample; the window's edges may cut a batch either way
        assert abs(got.counts.get(topic, 0) - per_batch * batches) <= 2 * per_batch, \
            (topic, got.counts)
        body = json.loads(got.first[topic])
        assert set(body["header"]["stamp"]) == {"sec", "nsec"}
        assert any(k != "header" for k in body)
    stamps = [json.loads(got.first[t]) for t in taxel_plots]
    assert all(isinstance(v, float) for s in stamps for k, v in s.items() if k != "header")
    # (this scene's object is free: no F/T mount, no /mount/wrench; test_unroll.py covers it)

    # the skills' services, as Foxglove services with the .srv halves as ros2msg schemas
    assert got.server_info["capabilities"].count("services") == 1, got.server_info
    run = got.services["/skills/surface_grasp"]
    assert run["type"] == "grasp_interfaces/srv/RunSkill"
    assert run["request"]["schemaEncoding"] == "ros2msg"
    assert "timeout_s" in run["request"]["schema"]
    assert "/skills/scene_change" not in got.services  # the simulator's handshake, not offered
    kind, body = call_when_served(f"ws://127.0.0.1:{port}", "/skills/cancel",
                                  serialize_message(Trigger.Request()))
    assert kind == "response", body
    answer = deserialize_message(body, Trigger.Response)
    assert isinstance(answer.success, bool) and answer.message, answer
    kind, why = call_service(f"ws://127.0.0.1:{port}", "/skills/surface_grasp", b"\x00\x01")
    assert kind == "failure" and why  # a malformed request is refused, the bridge lives on

    listening = [c for c in psutil.net_connections(kind="inet")
                 if c.status == psutil.CONN_LISTEN and c.laddr.port == port]
    assert listening and {c.laddr.ip for c in listening} == {"127.0.0.1"}, listening
    assert running.returncode is None  # every node still up


@pytest.mark.integration
@pytest.mark.timeout(600)
def test_a_skill_called_through_foxglove_runs_through_a_viewer_dropping_out(viz_graph):
    """surface_grasp started from the viewer's side (the Foxglove service, empty request =
    perception) while another viewer subscribes to everything and then vanishes mid-run: the
    skill ends as it would without viewers (not aborted / stalled) and the answer comes back."""
    import threading

    from grasp_interfaces.srv import RunSkill

    running, port = viz_graph
    url = f"ws://127.0.0.1:{port}"
    # the bridge reaches /skills/surface_grasp (a request the executor refuses, timeout_s < 0,
    # runs nothing) before the real call, so the viewer below drops out mid-skill, not while
    # the bridge's client is still matching the service
    kind, body = call_when_served(url, "/skills/surface_grasp",
                                  serialize_message(RunSkill.Request(timeout_s=-1.0)))
    assert kind == "response", body
    assert not deserialize_message(body, RunSkill.Response).accepted
    answer: dict = {}

    def run_skill() -> None:
        answer["call"] = call_service(url, "/skills/surface_grasp",
                                      serialize_message(RunSkill.Request()), timeout_s=480)

    caller = threading.Thread(target=run_skill, daemon=True)
    caller.start()
    dropped = watch(url, 4.0)  # subscribes to every channel, then closes mid-skill
    assert sum(dropped.counts.values()) > 0
    caller.join(timeout=500)
    kind, body = answer["call"]
    assert kind == "response", body
    response = deserialize_message(body, RunSkill.Response)
    assert response.accepted, response
    assert response.result.outcome not in ("aborted", "stalled", "timeout"), response.result
    assert running.returncode is None
