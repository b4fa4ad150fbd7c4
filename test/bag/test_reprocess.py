"""Offline reprocessing and replay of a recorded `grasp trial --ros` run.

One live trial is recorded; then (a) the bag is decoded by rosbags and, in a process that does
not import grasp_nodes, by mcap_ros2; (b) `grasp bag reprocess` rebuilds /contacts with no
simulator and no graph; (c) the bag's sensor topics are played into a fresh contact_detector
node whose /contacts are recorded. Every process is started by subprocess and killed at teardown.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from no_simulator import REFUSE_PYBULLET
from rosbags.highlevel import AnyReader

from grasp_nodes.bag.recorder import TopicSelection
from grasp_nodes.experiments.reprocess import bag_messages

pytestmark = pytest.mark.integration

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
PY = sys.executable
GRASP = [PY, "-m", "grasp_nodes.cli.main"]
SENSORS = ("/hand/piezo", "/hand/taxels", "/hand/flexure", "/hand/joint_states",
           "/hand/servo_states", "/arm/pose", "/sim/tick")

# every message decoded with mcap_ros2 from the embedded schemas; grasp_nodes is not imported
MCAP_DECODE = """
import json, sys
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
assert "grasp_nodes" not in sys.modules
counts = {}
for path in sys.argv[1:]:
    with open(path, "rb") as f:
        for _s, channel, _m, msg in make_reader(f, decoder_factories=[DecoderFactory()]
                                                ).iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
print(json.dumps(counts))
"""


class Procs:
    """Started processes; every one is killed at teardown whatever happened."""

    def __init__(self, env):
        self.env, self.procs = env, []

    def start(self, *args) -> subprocess.Popen:
        p = subprocess.Popen([*args], cwd=ROOT, env=self.env, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True, start_new_session=True)
        self.procs.append(p)
        return p

    def kill_all(self) -> None:
        for p in self.procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=10)
            p.stdout.close()


@pytest.fixture
def procs(env):
    ps = Procs(env)
    try:
        yield ps
    finally:
        ps.kill_all()


@pytest.fixture(scope="module")
def live_bag(env, tmp_path_factory) -> Path:
    bag = tmp_path_factory.mktemp("live") / "trial"
    out = subprocess.run([*GRASP, "trial", "feed_forward_grasp", "--object", "pvc_tube",
                          "--seed", "1", "--ros", "--record", str(bag), "--json"],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=150)
    assert bag.is_dir(), out.stdout[-2000:] + out.stderr[-2000:]
    return bag


@pytest.fixture(scope="module")
def reprocessed(env, live_bag, tmp_path_factory) -> tuple[dict, Path]:
    """(summary, output bag) of one `grasp bag reprocess` of the live bag, for every test that
    compares with it; the determinism test runs a second one of its own."""
    out = tmp_path_factory.mktemp("reprocessed") / "offline"
    return reprocess(env, live_bag, out), out


def contacts(path: Path) -> dict[int, tuple]:
    """tick -> (error_state, stale_inputs, per-link fields) of every /contacts message."""
    out = {}
    for _, m, _ in bag_messages(path, TopicSelection(("/contacts",))):
        out[int(m.tick)] = (int(m.error_state), tuple(m.stale_inputs), tuple(
            (lk.link_name, bool(lk.in_contact), int(lk.event), int(lk.sources),
             lk.location_along_link, lk.force_n, lk.piezo_snr, lk.deflection_rad)
            for lk in m.links))
    return out


def discrete(row: tuple) -> tuple:
    """Links, in_contact, events, sources (no floats)."""
    return row[0], row[1], tuple(lk[:4] for lk in row[2])


def same(a, b) -> bool:
    if isinstance(a, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, tuple):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


def events(rows: dict[int, tuple]) -> list[tuple[int, str, int]]:
    return sorted((t, lk[0], lk[2]) for t, r in rows.items() for lk in r[2] if lk[2] != 0)


def reprocess(env, bag: Path, out: Path) -> dict:
    r = subprocess.run([*GRASP, "bag", "reprocess", str(bag), "--out", str(out), "--json"],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def sensor_ticks(bag: Path) -> set[int]:
    return {int(m.tick) for _, m, _ in bag_messages(bag, TopicSelection(("/sim/tick",)))}


def assert_recorded_from_the_start(bag: Path) -> None:
    """The live comparisons need every tick the live detector answered: a recorder that
    subscribed the sensor topics late (after tick 0) gives an offline detector a different
    history (piezo baseline), so its events cannot match the live ones."""
    ticks, live = sensor_ticks(bag), set(contacts(bag))
    assert ticks and min(ticks) == min(live), (
        f"the recording misses the sensors of ticks {min(live)}..{min(ticks or {0}) - 1} "
        "that the live detector saw: the trial's recorder joined late")


def test_bag_decodes_with_rosbags_and_mcap_ros2(env, live_bag):
    counts: dict[str, int] = {}
    with AnyReader([live_bag]) as reader:
        for conn, _t, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    files = sorted(str(p) for p in live_bag.glob("*.mcap"))
    clean = {k: v for k, v in env.items() if k != "PYTHONPATH"}  # grasp_nodes not importable
    out = subprocess.run([PY, "-c", MCAP_DECODE, *files], cwd="/", env=clean,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr[-2000:]
    assert json.loads(out.stdout) == counts
    assert counts["/contacts"] > 10 and counts["/sim/tick"] > 10 and counts["/hand/piezo"] > 10


def test_reprocess_matches_live_contacts_and_is_deterministic(env, live_bag, reprocessed,
                                                              tmp_path):
    assert_recorded_from_the_start(live_bag)
    summary, first = reprocessed
    ticks = sensor_ticks(live_bag)
    assert summary["hand"] == "sdm"  # from the grasp_run metadata
    assert summary["written"]["/contacts"] == len(ticks) == summary["detector"]["ticks"]
    assert summary["written"]["/map/snapshot"] == 1
    live, off = contacts(live_bag), contacts(first)
    assert set(off) == ticks <= set(live)
    for tick in sorted(off):
        assert discrete(off[tick]) == discrete(live[tick]), f"tick {tick}"
    # same bag -> byte-identical payloads
    reprocess(env, live_bag, tmp_path / "b")
    from grasp_nodes.bag.reader import BagReader

    def payloads(p):
        return [(m.topic, m.log_time, bytes(m.data)) for m in BagReader(p).messages()]

    assert payloads(first) == payloads(tmp_path / "b")


def wait_for_line(proc: subprocess.Popen, text: str, timeout_s: float,
                  alive: tuple[subprocess.Popen, ...] = ()) -> None:
    """Block until a line of `proc`'s output contains `text`; fail with the output if it does
    not come or a process of `alive` ends first. A daemon thread keeps draining the pipe
    afterwards so the process never blocks on it."""
    lines: list[str] = []
    seen = threading.Event()

    def drain() -> None:
        try:
            for line in proc.stdout:
                lines.append(line)
                if text in line:
                    seen.set()
        except (ValueError, OSError):  # the pipe was closed at teardown
            pass

    threading.Thread(target=drain, daemon=True).start()
    deadline = time.monotonic() + timeout_s
    while not seen.wait(0.2) and time.monotonic() < deadline:
        for p in alive:
            if p.poll() is not None:
                pytest.fail(f"{p.args[:3]} ended (rc {p.returncode}) while waiting for "
                            f"{text!r}: {p.stdout.read()[-2000:]}")
    if not seen.is_set():
        pytest.fail(f"no {text!r} in the output of {proc.args[:4]}: " + "".join(lines)[-2000:])


def played_counts(stdout: str) -> dict[str, int]:
    """The player's closing `published TOPIC: N, ...` line as a dict."""
    for line in stdout.splitlines():
        if line.startswith("published "):
            return {t: int(n) for t, n in (kv.split(": ") for kv in
                                           line[len("published "):].split(", "))}
    return {}


def test_replay_into_fresh_detector_reproduces_live_events(env, live_bag, reprocessed, tmp_path,
                                                          procs):
    assert_recorded_from_the_start(live_bag)
    offline = contacts(reprocessed[1])
    played = tmp_path / "replayed"
    detector = procs.start(PY, "-m", "grasp_nodes.nodes.contact_detector_node", "--ros-args",
                           "--params-file", str(ROOT / "config" / "contact_detector.yaml"),
                           "-p", "hand:=sdm")
    rec = procs.start(*GRASP, "bag", "record", "-o", str(played), "/contacts")
    # the recorder subscribes /contacts once it has discovered the detector's publisher
    wait_for_line(rec, "recording /contacts", 60.0, alive=(detector,))
    play = subprocess.run([*GRASP, "bag", "play", str(live_bag), "--topics", *SENSORS,
                           "--wait-for-subscribers", "30"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=90)
    assert play.returncode == 0, play.stdout[-2000:] + play.stderr[-2000:]
    assert detector.poll() is None, "the contact_detector process ended during playback"
    # every recorded /sim/tick (re-announced copies of tick 0 included) went out
    assert played_counts(play.stdout)["/sim/tick"] == len(list(bag_messages(
        live_bag, TopicSelection(("/sim/tick",))))), play.stdout[-2000:]
    time.sleep(1.0)  # the last tick's /contacts
    rec.send_signal(signal.SIGINT)
    rec.wait(timeout=20)
    replayed, live = contacts(played), contacts(live_bag)
    assert set(replayed) == set(offline)
    # the replayed detector and the offline one saw the same messages: equal in every field
    for tick in sorted(offline):
        assert same(replayed[tick], offline[tick]), f"tick {tick}"
    # and the live contact events (onsets/removals per link and tick) are reproduced
    assert events(replayed) == [e for e in events(live) if e[0] in replayed]


# A node process whose interpreter cannot import pybullet (a finder refuses it, and so
# sim_bridge, whose package imports it): a graph on a real hand needs no simulator installed
# (issue #12 part 1). argv: module, then the node's ROS arguments.
NO_SIMULATOR_NODE = REFUSE_PYBULLET + """
module = importlib.import_module(sys.argv[1])
loaded = sorted(m for m in sys.modules if m.split(".")[0] in ("pybullet", "sim_bridge"))
print(sys.argv[1], "imported; simulator modules loaded:", loaded or "none", flush=True)
sys.argv = sys.argv[1:]
sys.exit(module.main())
"""
# what the three nodes subscribe to of a recorded SDM trial
NODE_INPUTS = (*SENSORS, "/arm/velocity", "/mount/wrench")


def wait_for_lines(proc: subprocess.Popen, texts: tuple[str, ...], timeout_s: float,
                   alive: tuple[subprocess.Popen, ...] = ()) -> list[str]:
    """Block until `proc` printed a line containing each of `texts` (like wait_for_line);
    returns the lines so far, which a daemon thread keeps extending."""
    lines: list[str] = []

    def drain() -> None:
        try:
            for line in proc.stdout:
                lines.append(line)
        except (ValueError, OSError):  # the pipe was closed at teardown
            pass

    threading.Thread(target=drain, daemon=True).start()
    deadline = time.monotonic() + timeout_s
    while not all(any(t in ln for ln in lines) for t in texts):
        for p in (proc, *alive):
            if p.poll() is not None:
                pytest.fail(f"{p.args[:3]} ended (rc {p.returncode}) while waiting for "
                            f"{texts}: " + "".join(lines)[-3000:])
        if time.monotonic() > deadline:
            pytest.fail(f"no {texts} in the output of {proc.args[:4]}: "
                        + "".join(lines)[-3000:])
        time.sleep(0.2)
    return lines


def test_nodes_run_on_recorded_topics_without_pybullet(env, live_bag, tmp_path, procs):
    cfg = ROOT / "config"
    nodes = [procs.start(PY, "-c", NO_SIMULATOR_NODE, f"grasp_nodes.nodes.{module}",
                         "--ros-args", "--params-file", str(cfg / f"{name}.yaml"),
                         "-p", "hand:=sdm")
             for module, name in (("contact_detector_node", "contact_detector"),
                                  ("space_sweeper_node", "space_sweeper"),
                                  ("skill_executor_node", "skill_executor"))]
    logs = [wait_for_lines(p, ("simulator modules loaded: none",), 120.0) for p in nodes]
    out = tmp_path / "answers"
    topics = ("/contacts", "/control/command", "/map/snapshot")
    rec = procs.start(*GRASP, "bag", "record", "-o", str(out), *topics)
    wait_for_lines(rec, tuple(f"recording {t}" for t in topics), 90.0, alive=tuple(nodes))
    # --delay: the player starts once each topic has *a* reader; let the other nodes' readers
    # match too (DDS discovery on a loaded machine), or their first ticks are lost. Real
    # time: played faster, a loaded machine makes the nodes drop ticks (seen at 2x and 4x).
    play = subprocess.run([*GRASP, "bag", "play", str(live_bag), "--topics", *NODE_INPUTS,
                           "--wait-for-subscribers", "30", "--delay", "2"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=120)
    assert play.returncode == 0, play.stdout[-2000:] + play.stderr[-2000:]
    time.sleep(1.0)  # the last tick's answers
    for p, log in zip(nodes, logs, strict=True):
        assert p.poll() is None, f"{p.args[3]} ended during playback: " + "".join(log)[-3000:]
        assert not any("a callback raised" in ln for ln in log), "".join(log)[-3000:]
    rec.send_signal(signal.SIGINT)
    rec.wait(timeout=20)
    ticks = sorted(sensor_ticks(live_bag))
    answered = sorted(contacts(out))
    # from the first tick it saw, the detector answered every tick to the end of the trial
    assert len(answered) > len(ticks) // 2, f"answered {answered[:5]}... of {len(ticks)}"
    assert answered == [t for t in ticks if t >= answered[0]]
    commands = {int(m.tick) for _, m, _ in bag_messages(out, TopicSelection(
        ("/control/command",)))}
    assert commands >= set(answered)  # the idle executor held the hand at each of those ticks
    snapshots = [m for _, m, _ in bag_messages(out, TopicSelection(("/map/snapshot",)))]
    assert snapshots, "the mapper published no snapshot"
    assert snapshots[-1].count_per_state[1] > 0  # the recorded finger swept cells EMPTY


def test_reprocess_of_a_namespaced_bag_reads_and_writes_the_namespace(env, live_bag, reprocessed,
                                                                      tmp_path):
    """A graph started with namespace:=left records /left/hand/piezo ...; `grasp bag reprocess
    --namespace left` gives the same outputs as the bag without it, under /left/."""
    from grasp_nodes.bag.reader import BagReader
    from grasp_nodes.bag.recorder import BagWriter

    left = tmp_path / "left"
    reader = BagReader(live_bag, strict=True)
    with BagWriter(left, None, reader.run_metadata()) as writer:
        for m in reader.messages():
            topic = m.topic if m.topic in ("/clock", "/tf", "/tf_static", "/diagnostics",
                                           "/rosout") else "/left" + m.topic
            writer.add_topic(topic, m.msgtype)
            writer.write(topic, bytes(m.data), m.log_time, m.publish_time)
    plain, plain_out = reprocessed
    r = subprocess.run([*GRASP, "bag", "reprocess", str(left), "--out", str(tmp_path / "ns"),
                        "--namespace", "left", "--json"],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    namespaced = json.loads(r.stdout.strip().splitlines()[-1])
    assert namespaced["inputs"] == plain["inputs"] > 0
    assert namespaced["written"] == {"/left" + t: n for t, n in plain["written"].items()}

    def payloads(p, strip=""):
        return [(m.topic[len(strip):], m.log_time, bytes(m.data))
                for m in BagReader(p).messages()]

    assert payloads(tmp_path / "ns", "/left") == payloads(plain_out)
