"""Soak: one default graph, scene changes and perception skills back to back (`grasp soak`).

For `minutes` of wall time the graph (config/graph.yaml: sim_bridge, contact_detector,
space_sweeper, skill_executor; lockstep, or real-time pacing) runs rounds of: a scene change
(`/sim/reset`, or `/sim/load_scene` of the next scene of `SCENES`: the wrench moved and
turned), an empty skill request (perception picks the target, §5.4.1) and the lab's judgement
(3 s shake when the skill claims success). Every topic is recorded to `<out>/bag`.

Reported (`<out>/soak.json`, printed): rounds, answered rate (every call answered within its
bound), success rate (held through the shake), wall time per round, node RSS growth (psutil,
from the end of the first round — imports and first-scene caches — to the end), and lost
messages: for every recorded /sim/tick, the messages it announced against the distinct messages
the recorder got in that tick's window (`lost_messages`, meaningful in real-time pacing; a
lockstep simulator re-sends a waiting tick, so there a loss shows only as a slower tick).
"""

from __future__ import annotations

import bisect
import dataclasses
import itertools
import json
import statistics
import struct
import time
from collections import defaultdict
from pathlib import Path

import psutil
from rclpy.serialization import deserialize_message

from grasp_nodes.bag.reader import BagReader
from grasp_nodes.bag.recorder import TopicSelection
from grasp_nodes.bag.typestore import message_class
from grasp_nodes.core.config_files import CONFIG_DIR
from grasp_nodes.core.errors import GraspNodesError
from grasp_nodes.experiments.skill_client import SkillClient
from grasp_nodes.experiments.sweep import write_atomic
from grasp_nodes.launch import launch, load_graph
from grasp_nodes.launch.recording import GraphRecorder
from grasp_nodes.nodes.recorder_node import STATS_METADATA_NAME

DEFAULT_GRAPH = CONFIG_DIR / "graph.yaml"
# (skill, object spec, [x, y, yaw] of the object): the demo's surface grasp from perception
# (§5.4.1, §6.3.1) with the wrench moved and turned between loads, so a stale image would
# send the hand to where the wrench was
SCENES = (("surface_grasp", "allen_wrench", (0.0, 0.0, 0.0)),
          ("surface_grasp", "allen_wrench", (0.03, -0.02, 0.5)),
          ("surface_grasp", "allen_wrench", (-0.02, 0.03, -0.4)))
SKILL_TIMEOUT_S = 300.0  # wall bound of one skill call: past it the call counts unanswered
_STAMP = struct.Struct("<iI")  # std_msgs/Header.stamp right after the 4-byte CDR header


@dataclasses.dataclass
class Round:
    """One round: scene change, skill, judgement, and how each call went."""

    index: int
    change: str  # "reset" | "load"
    skill: str
    object: str
    answered: bool = True
    accepted: bool = False
    outcome: str = ""
    success: bool = False
    reason: str = ""
    wall_s: float = 0.0
    skill_wall_s: float = 0.0
    # wall clock (time.time_ns) around the judge's shake: the simulator steps it without
    # announcing ticks, so tick numbers jump by its length (not a loss; lost_messages)
    shake_ns: tuple[int, int] | None = None
    rss_mb: dict[str, float] = dataclasses.field(default_factory=dict)  # per node, after it


def soak_graph(realtime: bool, graph: str | Path | None = None):
    """The default graph, with real-time pacing if asked."""
    spec = load_graph(graph or DEFAULT_GRAPH)
    if not realtime:
        return spec
    nodes = tuple(dataclasses.replace(n, parameters={**n.parameters, "pacing": "realtime"})
                  if n.name == "sim_bridge" else n for n in spec.nodes)
    return dataclasses.replace(spec, nodes=nodes)


def run_soak(minutes: float, out: str | Path, realtime: bool = False,
             graph: str | Path | None = None, say=print) -> dict:
    """Soak for `minutes`; writes <out>/soak.json and <out>/bag; returns the summary.

    soak.json is rewritten after every round (`"complete": false`, no message count), so a
    soak that is killed still leaves its rounds. SIGINT/SIGTERM (a KeyboardInterrupt or the
    launcher's SystemExit) end the rounds early: the graph and the recorder stop as usual,
    the report is written in full with `"stopped"` naming the signal, and the exception goes
    on to the caller."""
    out = Path(out)
    if out.exists() and any(out.iterdir()):
        raise GraspNodesError(f"--out {out}: exists and is not empty (choose a new directory)")
    out.mkdir(parents=True, exist_ok=True)
    rounds: list[Round] = []
    rss: dict[str, dict[str, int]] = {"start": {}, "end": {}}
    stopped: BaseException | None = None
    with launch(soak_graph(realtime, graph)) as running:
        running.wait_ready(180.0)
        recorder = GraphRecorder(out / "bag", running.domain_id,
                                 {"command": "grasp soak", "pacing": _pacing(realtime)},
                                 running.log.say)
        try:
            recorder.wait_recording()
            _soak_rounds(running, minutes, rounds, rss, say,
                         lambda: _write(out, summarise(rounds, rss, minutes, realtime), rounds,
                                        complete=False))
        except (KeyboardInterrupt, SystemExit) as exc:  # stop now, but keep what was run
            stopped = exc
            say(f"[soak] stopped ({_signal_name(exc)}) after {len(rounds)} rounds: "
                "writing the report")
            rss["end"] = _rss(running)
        finally:
            recorder.stop()
    summary = summarise(rounds, rss, minutes, realtime)
    if stopped is not None:
        summary["stopped"] = _signal_name(stopped)
    summary["messages"] = lost_messages(out / "bag", [r.shake_ns for r in rounds if r.shake_ns])
    summary["diagnostics"] = node_diagnostics(out / "bag")
    summary["recorder"] = recorder_report(out / "bag")
    _write(out, summary, rounds, complete=True)
    say(format_summary(summary))
    if stopped is not None:
        raise stopped
    return summary


def _write(out: Path, summary: dict, rounds: list[Round], complete: bool) -> None:
    """soak.json, replaced atomically (a stop during the write keeps the previous one)."""
    write_atomic(out / "soak.json", json.dumps(
        {"complete": complete, "summary": summary,
         "rounds": [dataclasses.asdict(r) for r in rounds]}, indent=2))


def _signal_name(exc: BaseException) -> str:
    return "SIGINT" if isinstance(exc, KeyboardInterrupt) else "SIGTERM/SIGHUP"


def _pacing(realtime: bool) -> str:
    return "realtime" if realtime else "lockstep"


def _soak_rounds(running, minutes: float, rounds: list[Round], rss: dict, say,
                 checkpoint) -> None:
    """Rounds until `minutes` are up; fills `rss` (per node after round 1 and at the end) and
    calls `checkpoint()` after every round."""
    deadline = time.monotonic() + 60.0 * minutes
    with SkillClient(running.domain_id, "grasp_soak") as client:
        while time.monotonic() < deadline or not rounds:
            rounds.append(_round(client, len(rounds)))
            r = rounds[-1]
            say(f"[soak] round {r.index}: {r.change} {r.object}, {r.skill}: {r.outcome} "
                f"({'held' if r.success else r.reason[:60]}) {r.wall_s:.1f} s")
            rss["end"] = _rss(running)
            r.rss_mb = {k: v / 2**20 for k, v in rss["end"].items()}
            if len(rounds) == 1:
                rss["start"] = rss["end"]
            checkpoint()


def _round(client: SkillClient, index: int) -> Round:
    """Round 0 and every odd round load the next scene of SCENES; even rounds reset the one
    loaded last."""
    load = index == 0 or index % 2 == 1
    skill, spec, pose = SCENES[((index + 1) // 2) % len(SCENES)]
    r = Round(index, "load" if load else "reset", skill, f"{spec} at {list(pose)}")
    t0 = time.monotonic()
    try:
        if load:
            client.load_scene("ihy", spec, "free", pose=pose)
        else:
            client.reset()
        t1 = time.monotonic()
        result = client.run(skill, timeout_s=SKILL_TIMEOUT_S)
        r.skill_wall_s = time.monotonic() - t1
        r.accepted, r.outcome, r.reason = True, result["outcome"], result["reason"]
        shake_from = time.time_ns()
        verdict = client.judge(result["outcome"], shake=bool(result["success"]))
        if result["success"]:
            r.shake_ns = (shake_from, time.time_ns())
        r.success = bool(result["success"]) and bool(verdict.get("success"))
        if result["success"] and not r.success:
            r.outcome, r.reason = verdict.get("outcome", ""), verdict.get("reason", "")
    except GraspNodesError as exc:  # refused (answered) or no answer in time
        r.reason = str(exc)
        r.answered = "refused" in r.reason
    r.wall_s = time.monotonic() - t0
    return r


def _rss(running) -> dict[str, int]:
    out = {}
    for name, pid in running.pids().items():
        try:
            out[name] = psutil.Process(pid).memory_info().rss
        except psutil.NoSuchProcess:
            out[name] = 0
    return out


def summarise(rounds: list[Round], rss: dict, minutes: float, realtime: bool) -> dict:
    walls = [r.wall_s for r in rounds]
    growth = {name: (rss["end"].get(name, 0) - start) / start
              for name, start in rss["start"].items() if start > 0}
    return {
        "minutes": minutes, "pacing": _pacing(realtime), "rounds": len(rounds),
        "answered_rate": sum(r.answered for r in rounds) / max(len(rounds), 1),
        "success_rate": sum(r.success for r in rounds) / max(len(rounds), 1),
        "outcomes": dict(sorted(_count(r.outcome or "no answer" for r in rounds).items())),
        "wall_per_round_s": {"median": statistics.median(walls) if walls else None,
                             "max": max(walls, default=None)},
        "rss_start_mb": {k: v / 2**20 for k, v in rss["start"].items()},
        "rss_growth": growth, "rss_growth_max": max(growth.values(), default=None),
        "rss_growth_second_half": _second_half_growth(rounds),
    }


def _second_half_growth(rounds: list[Round]) -> dict[str, float]:
    """RSS growth per node from the middle round to the last: near 0 when the growth over the
    whole soak was warm-up (allocator pools, DDS histories filling) rather than a leak."""
    with_rss = [r.rss_mb for r in rounds if r.rss_mb]
    if len(with_rss) < 3:
        return {}
    mid, end = with_rss[len(with_rss) // 2], with_rss[-1]
    return {k: (end.get(k, 0.0) - v) / v for k, v in mid.items() if v > 0}


def _count(items) -> dict[str, int]:
    out: dict[str, int] = defaultdict(int)
    for item in items:
        out[item] += 1
    return dict(out)


EDGE_NS = 2_000_000_000  # recorder receive time left out at the end (its queue at the stop)


def lost_messages(bag: str | Path, shakes=()) -> dict:
    """Announced (SimTick counts) against recorded distinct messages per tick window.

    Left out: the first recorded tick (the recording began inside it), per topic the ticks
    before its first recorded message (the recorder subscribes topic by topic as it discovers
    them), and the ticks the recorder received in its last EDGE_NS (their messages may still
    have been queued when it stopped). A message is told apart from a lockstep re-send by its stamp.

    Also: `ticks_missing`, tick numbers absent between consecutive recorded ticks of an epoch
    (SimTicks the recorder lost: their messages are in no count), except across a judge's
    shake (`shakes`: wall-clock ns windows; the simulator steps the shake without announcing
    ticks, which the recorder's receive times straddle), and `ticks_answered`, compared ticks
    whose /control/command the bag has (the skill executor answers every tick; a lower bound
    when the recorder loses messages)."""

    ticks: dict[tuple[int, int], tuple[int, object]] = {}
    stamps: dict[str, set[int]] = defaultdict(set)
    answered: set[tuple[int, int]] = set()
    classes: dict[str, type] = {}
    last_ns = 0
    for m in BagReader(bag).messages():
        last_ns = max(last_ns, m.log_time)
        if m.topic in ("/sim/tick", "/control/command"):
            cls = classes.setdefault(m.topic, message_class(m.msgtype))
            msg = deserialize_message(m.data, cls)
            key = (int(msg.epoch), int(msg.tick))
            if m.topic == "/sim/tick":
                ticks.setdefault(key, (m.log_time, msg))
            else:
                answered.add(key)
        elif len(m.data) >= 12:
            sec, nsec = _STAMP.unpack_from(m.data, 4)
            stamps[m.topic].add(sec * 1_000_000_000 + nsec)
    kept = [msg for t, msg in list(ticks.values())[1:] if t <= last_ns - EDGE_NS]
    out = _compare(kept, {k: sorted(v) for k, v in stamps.items()})
    out["ticks_missing"] = _missing_ticks(
        {key: log_time for key, (log_time, _) in ticks.items()}, shakes)
    out["ticks_answered"] = sum((int(t.epoch), int(t.tick)) in answered for t in kept)
    return out


DIAGNOSTICS = ("skill_executor: tick intake", "contact_detector: processing")


def node_diagnostics(bag: str | Path) -> dict[str, dict[str, str]]:
    """The last recorded /diagnostics status of each of DIAGNOSTICS (cumulative counters of
    the executor's tick intake and the detector's tick processing), as {name: {key: value}}."""
    out: dict[str, dict[str, str]] = {}
    cls = None
    for m in BagReader(bag).messages():
        if m.topic != "/diagnostics":
            continue
        cls = cls or message_class(m.msgtype)
        for status in deserialize_message(m.data, cls).status:
            if status.name in DIAGNOSTICS:
                out[status.name] = {kv.key: kv.value for kv in status.values}
    return out


LAG_TOPIC = "/diagnostics"  # stamped with its node's wall clock (not sim time)


def recorder_report(bag: str | Path) -> dict:
    """What the recorder itself says about its intake: per topic the messages it took from
    DDS, wrote, and DDS reported lost to it (its `grasp_record_stats` record; "lost": published
    but never delivered to its reader, e.g. the writer's history moved past them first), and
    its intake lag: receive (log) time minus wall-clock stamp of every /diagnostics message,
    in s (how far behind the recorder's queue ran; its reader queue holds
    recorder_node.SUBSCRIPTION_DEPTH messages per topic)."""
    reader = BagReader(bag)
    stats: dict[str, dict[str, int]] = defaultdict(dict)
    for name, data in reader.scan()["metadata"]:
        if name == STATS_METADATA_NAME:
            for key, value in data.items():
                topic, _, field = key.rpartition("/")
                stats[topic][field] = int(value)
    lags = []
    for m in reader.messages(TopicSelection((LAG_TOPIC,))):
        if len(m.data) >= 12:
            sec, nsec = _STAMP.unpack_from(m.data, 4)
            lags.append((m.log_time - (sec * 1_000_000_000 + nsec)) / 1e9)
    lost = {t: s["lost"] for t, s in stats.items() if s.get("lost")}
    return {"received_total": sum(s.get("received", 0) for s in stats.values()),
            "written_total": sum(s.get("written", 0) for s in stats.values()),
            "dds_lost": lost, "dds_lost_total": sum(lost.values()),
            "lag_s": {"p50": _quantile(lags, 0.5), "p99": _quantile(lags, 0.99),
                      "max": max(lags, default=None), "n": len(lags)}}


def _quantile(values: list[float], q: float) -> float | None:
    if not values:
        return None
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def _missing_ticks(ticks: dict[tuple[int, int], int], shakes=()) -> int:
    """Tick numbers absent between consecutive recorded ticks of each epoch ({(epoch, tick):
    receive ns}), except in a gap whose receive times straddle one of `shakes` (ns windows)."""
    by_epoch: dict[int, list[tuple[int, int]]] = defaultdict(list)
    for (epoch, tick), ns in ticks.items():
        by_epoch[epoch].append((tick, ns))
    missing = 0
    for recorded in by_epoch.values():
        recorded.sort()
        for (a, a_ns), (b, b_ns) in itertools.pairwise(recorded):
            if b - a > 1 and not any(a_ns <= end and start <= b_ns for start, end in shakes):
                missing += b - a - 1
    return missing


def _compare(ticks: list, stamps: dict[str, list[int]]) -> dict:
    announced: dict[str, int] = defaultdict(int)
    received: dict[str, int] = defaultdict(int)
    for tm in ticks:
        end = (int(tm.epoch_start.sec) * 1_000_000_000 + round(tm.sim_time_s * 1e9))
        start = end - round(tm.period_s * 1e9)
        for topic, n in zip(tm.topics, tm.message_counts, strict=False):
            got = stamps.get(topic, [])
            if got and end + 1000 < got[0]:
                continue  # before the recorder's subscription to this topic matched
            # (start, end] with TickAssembler's 1 us tolerance; a batch is stamped at its first
            # sample, inside the window like the rest
            k = bisect.bisect_right(got, end + 1000) - bisect.bisect_right(got, start + 1000)
            announced[topic] += int(n)
            received[topic] += min(k, int(n))
    lost = {t: announced[t] - received[t] for t in announced}
    return {"ticks": len(ticks), "announced": dict(announced), "lost": lost,
            "lost_total": sum(lost.values()), "announced_total": sum(announced.values())}


def format_summary(s: dict) -> str:
    msgs = s.get("messages", {})
    wall = s["wall_per_round_s"]
    stopped = f", stopped by {s['stopped']}" if s.get("stopped") else ""
    lines = [
        f"soak: {s['rounds']} rounds in {s['minutes']:g} min ({s['pacing']}{stopped})",
        f"  answered      : {100 * s['answered_rate']:.1f} %",
        f"  success       : {100 * s['success_rate']:.1f} %  {s['outcomes']}",
        f"  wall per round: median {_seconds(wall['median'])}, max {_seconds(wall['max'])}",
        "  RSS growth    : " + ", ".join(f"{k} {100 * v:+.1f} %"
                                         for k, v in sorted(s["rss_growth"].items()))
        + ("; second half: " + ", ".join(f"{k} {100 * v:+.1f} %" for k, v in
                                         sorted(s["rss_growth_second_half"].items()))
           if s.get("rss_growth_second_half") else ""),
        f"  messages      : {msgs.get('lost_total', 0)} lost of "
        f"{msgs.get('announced_total', 0)} announced in {msgs.get('ticks', 0)} ticks "
        f"({msgs.get('ticks_missing', 0)} ticks missing from the bag, "
        f"{msgs.get('ticks_answered', 0)} answered)",
        *(f"  {name}: " + ", ".join(f"{k} {v}" for k, v in values.items())
          for name, values in s.get("diagnostics", {}).items()),
    ]
    rec = s.get("recorder")
    if rec:
        lag = rec["lag_s"]
        lines.append(f"  recorder      : {rec['written_total']} written of "
                     f"{rec['received_total']} taken, {rec['dds_lost_total']} lost in DDS "
                     f"{rec['dds_lost'] or ''}; intake lag p50 {_seconds(lag['p50'], 3)}, "
                     f"p99 {_seconds(lag['p99'], 3)}, max {_seconds(lag['max'], 3)}")
    return "\n".join(lines)


def _seconds(value: float | None, digits: int = 1) -> str:
    return "-" if value is None else f"{value:.{digits}f} s"
