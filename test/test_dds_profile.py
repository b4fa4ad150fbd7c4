"""The shipped Fast DDS profile: loopback only, and a service reply wait that survives discovery
under load. (Fast DDS ignores a profile it cannot parse without a word and falls back to every
interface: test_launch_api's bound-address check is what catches that.)"""

from __future__ import annotations

import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import launch_fixtures
import pytest

from grasp_nodes.dds import PROFILE_VARS, default_profile

pytestmark = pytest.mark.integration

ros_domain = launch_fixtures.ros_domain

NS = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
MIN_REPLY_WAIT_S = 1.0  # rmw_fastrtps' default 100 ms lost a save_map reply on a loaded CI run

# A service and 20 clients, each created fresh and called once: every call is a new discovery
# race between the request and the client's reply reader (the case the reply wait covers).
CALLS = """
import sys, time, rclpy
from rclpy.executors import SingleThreadedExecutor
from std_srvs.srv import SetBool
rclpy.init()
server = rclpy.create_node("profile_server")
client_node = rclpy.create_node("profile_client")
def echo(req, resp):
    resp.success = req.data
    resp.message = "echo"
    return resp
server.create_service(SetBool, "echo", echo)
ex = SingleThreadedExecutor()
ex.add_node(server); ex.add_node(client_node)
answered = 0
for i in range(20):
    cli = client_node.create_client(SetBool, "echo")
    deadline = time.monotonic() + 10.0
    while not cli.service_is_ready() and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.05)
    fut = cli.call_async(SetBool.Request(data=bool(i % 2)))
    while not fut.done() and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.05)
    answered += fut.done() and fut.result().success == bool(i % 2)
    client_node.destroy_client(cli)
print("answered", answered)
rclpy.shutdown()
"""


def profile_root() -> ET.Element:
    return ET.parse(default_profile()).getroot()


def test_profile_uses_only_loopback_udp() -> None:
    root = profile_root()
    participant = root.find(".//f:participant[@is_default_profile='true']", NS)
    assert participant is not None
    assert participant.findtext(".//f:useBuiltinTransports", namespaces=NS) == "false"
    used = {t.text for t in participant.iterfind(".//f:userTransports/f:transport_id", NS)}
    types = {d.findtext("f:transport_id", namespaces=NS): d.findtext("f:type", namespaces=NS)
             for d in root.iterfind(".//f:transport_descriptor", NS)}
    assert {types[t] for t in used} == {"UDPv4"}  # no SHM: see the profile's comment
    addresses = {a.text for a in root.iter(f"{{{NS['f']}}}address")}
    assert addresses == {"127.0.0.1"}


# A publisher and a subscriber that have matched, then SIGKILLed (no clean-up runs).
TALK = """
import sys, time, rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node("shm_" + sys.argv[1])
if sys.argv[1] == "pub":
    pub = node.create_publisher(String, "shm_probe", 10)
    while pub.get_subscription_count() < 1:
        time.sleep(0.05)
else:
    sub = node.create_subscription(String, "shm_probe", lambda m: None, 10)
    while sub.get_publisher_count() < 1:
        time.sleep(0.05)
print("matched", flush=True)
time.sleep(60)
"""


def _shm_entries() -> set[str]:
    """Fast DDS's /dev/shm names: transport segments and port mutexes (fastrtps_*,
    sem.fastrtps_*) and data-sharing segments (fast_datasharing_*)."""
    shm = Path("/dev/shm")
    return {p.name for p in shm.iterdir() if "fast" in p.name} if shm.is_dir() else set()


def test_a_killed_node_leaves_no_shared_memory_behind(ros_domain) -> None:
    """Fast DDS's SHM ports and their named mutexes outlive a SIGKILLed process and broke
    later discovery on this machine; with the shipped profile a node makes none at all."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain),
               **{var: str(default_profile()) for var in PROFILE_VARS})
    before = _shm_entries()
    procs = [subprocess.Popen([sys.executable, "-c", TALK, role], env=env, text=True,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE)
             for role in ("pub", "sub")]
    try:
        for p in procs:
            assert p.stdout.readline().strip() == "matched", p.stderr.read()[-2000:]
        during = _shm_entries()
    finally:
        for p in procs:
            p.kill()
            p.communicate(timeout=10)
    assert during - before == set() and _shm_entries() - before == set()


def test_service_replies_wait_at_least_a_second_for_the_client() -> None:
    reply = profile_root().find(".//f:publisher[@profile_name='service']", NS)
    assert reply is not None, "no 'service' publisher profile: replies wait only 100 ms"
    wait = reply.find("f:qos/f:reliability/f:max_blocking_time", NS)
    seconds = float(wait.findtext("f:sec", "0", NS)) + float(wait.findtext("f:nanosec", "0",
                                                                            NS)) * 1e-9
    assert seconds >= MIN_REPLY_WAIT_S


def test_fresh_clients_get_every_reply(ros_domain) -> None:
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain),
               **{var: str(default_profile()) for var in PROFILE_VARS})
    run = subprocess.run([sys.executable, "-c", CALLS], env=env, capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert "answered 20" in run.stdout, run.stdout + run.stderr
