"""Offline reprocessing plug point: run processors (contact detector, mapper, ...) over a bag.

A processor is any object with `process(topic, msg, t_ns)` returning an iterable of
`(out_topic, out_msg)` (or None), and optionally `finish()` returning the same at the end.
`reprocess` feeds every (topic, msg, t) to every processor in order and yields their outputs
stamped with the input's time; a processor also sees what the processors before it produced
(the mapper takes the detector's /contacts), so `grasp bag reprocess` is: bag_messages ->
reprocess -> write to a new bag.

`reprocess_bag` runs the contact detector and the space sweeper over a bag's sensor topics with
no simulator and no ROS graph: ticks are rebuilt with the nodes' own TickAssembler and the
per-tick code is the nodes' own (contact_detector_tick.check_input/detect_tick/joint_angles_msg,
space_sweeper_tick.ready_ticks/map_tick/snapshot_msg). Differences from a live node, all
because a bag has no wall clock: an announced tick that never completes is released only when a
newer tick completes or at the end of the bag (never by `tick_timeout_s`); /map/snapshot is
written once, at the end, stamped with the last tick's sim time (the node publishes at
`publish_rate_hz` of wall time); /diagnostics is not produced. A new scene epoch in the bag
(a load or reset, docs/design.md "Epochs and ticks") starts a fresh detector and map, as in
the nodes.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any, ClassVar, Protocol

import yaml
from rclpy.serialization import deserialize_message, serialize_message

from grasp_nodes.bag import typestore
from grasp_nodes.bag.errors import BagError
from grasp_nodes.bag.reader import BagReader
from grasp_nodes.bag.recorder import BagWriter, TopicSelection, WriterOptions, git_revision
from grasp_nodes.core.config_files import CONFIG_DIR
from grasp_nodes.core.contact_fusion import DEFAULT_PARAMS, HandContactDetector
from grasp_nodes.core.errors import GraspNodesError, MapError
from grasp_nodes.core.hand_description import hand_info
from grasp_nodes.core.param_schema import flatten_ros_params
from grasp_nodes.core.ros_names import in_namespace, normalise_namespace
from grasp_nodes.core.space_sweeper import SpaceSweeper
from grasp_nodes.core.space_sweeper.finger_state import kinematics_for
from grasp_nodes.nodes import contact_detector_tick as cd
from grasp_nodes.nodes import space_sweeper_tick as ss
from grasp_nodes.ros_conversions import TOPICS, TickAssembler, joint_sample_from_msg, to_time

CONFIG = CONFIG_DIR
OUT_TYPES = {"/contacts": "grasp_interfaces/msg/ContactState",
             "/hand/joint_angles": "sensor_msgs/msg/JointState",
             "/map/snapshot": "grasp_interfaces/msg/MapSnapshot"}


class Processor(Protocol):
    def process(self, topic: str, msg: Any, t_ns: int) -> Iterable[tuple[str, Any]] | None: ...


def bag_messages(path: str | Path, selection: TopicSelection | None = None,
                 decode: str = "rclpy") -> Iterator[tuple[str, Any, int]]:
    """(topic, message, log time ns) in log-time order.

    decode="rclpy": rosidl message objects (needs the interface packages installed);
    decode="rosbags": rosbags dataclasses built from the bag's embedded schemas only.
    """
    reader = BagReader(path, strict=True)
    if decode == "rosbags":
        dec = reader.decoder()
        for m in reader.messages(selection):
            yield m.topic, dec(m), m.log_time
        return
    if decode != "rclpy":
        raise ValueError(f"decode must be 'rclpy' or 'rosbags', got {decode!r}")

    classes: dict[str, type] = {}
    for m in reader.messages(selection):
        cls = classes.get(m.msgtype) or classes.setdefault(m.msgtype,
                                                           typestore.message_class(m.msgtype))
        yield m.topic, deserialize_message(m.data, cls), m.log_time


def reprocess(messages: Iterable[tuple[str, Any, int]],
              processors: Sequence[Processor]) -> Iterator[tuple[str, Any, int]]:
    """Feed each message to every processor in order, and what a processor produces to the
    processors after it; yield every (out_topic, out_msg, t_ns) produced."""
    t_last = 0
    for topic, msg, t in messages:
        t_last = t
        yield from _cascade(processors, [(topic, msg)], t)
    for i, proc in enumerate(processors):
        finish = getattr(proc, "finish", None)
        outs = list(finish() or ()) if finish is not None else []
        for out_topic, out_msg in outs:
            yield out_topic, out_msg, t_last
        yield from _cascade(processors[i + 1:], outs, t_last)


def _cascade(processors, items: list, t: int) -> Iterator[tuple[str, Any, int]]:
    """Items through processors[0]; items and its outputs through processors[1]; and so on."""
    for proc in processors:
        outs = [o for topic, msg in items for o in (proc.process(topic, msg, t) or ())]
        for out_topic, out_msg in outs:
            yield out_topic, out_msg, t
        items = items + outs


# ---------------------------------------------------------------- the two processors


class ContactDetectorProcessor:
    """The contact_detector node's sim_tick path, offline: checks, assembly, update, messages."""

    def __init__(self, hand: str, params: dict | None = None, frame_id: str = "hand",
                 calibration_file: str = "") -> None:
        self._cd = cd
        self._params = {**DEFAULT_PARAMS, **(params or {})}
        self._calibration_file = calibration_file
        self._build(hand)
        self.assembler = cd.OverdueTickAssembler(set(cd.KINDS), accept=self._accept_for_hand)
        self.frame_id = frame_id
        self.kind_of = {TOPICS[k]: k for k in (*cd.KINDS, "tick")}
        self.stats = {"ticks": 0, "failed_updates": 0, "rejected": 0, "forced": 0}

    def _build(self, hand: str) -> None:
        """A fresh detector for `hand` (at the start and at every new epoch, as the node)."""
        self.hand = self._cd.resolve_hand(hand)
        self.detector = HandContactDetector(self.hand, self._params)
        self.flexure_angles = (self._cd.FlexureAngles(self.hand, self._calibration_file)
                               if self.hand.flexure_joints else None)
        self.checker = self._cd.MessageChecker(
            self.hand, self.flexure_angles.n_channels if self.flexure_angles else None)

    def _accept_for_hand(self, kind: str, msg) -> bool:
        try:
            self.checker.check_hand(kind, msg)
        except self._cd.INPUT_ERRORS:
            self.stats["rejected"] += 1
            return False
        return True

    @property
    def input_topics(self) -> tuple[str, ...]:
        return tuple(self.kind_of)

    def process(self, topic: str, msg: Any, t_ns: int) -> list[tuple[str, Any]]:
        kind = self.kind_of.get(topic)
        if kind is None:
            return []
        try:
            self._cd.check_input(self.checker, kind, msg, hand_part=False)
        except self._cd.INPUT_ERRORS:
            self.stats["rejected"] += 1
            return []
        epoch = self.assembler.epoch
        self.assembler.add(kind, msg)
        if epoch is not None and self.assembler.epoch != epoch:
            self._build(self.assembler.hand or self.hand.name)
        # no wall clock offline: only a newer complete tick releases an incomplete one
        return self._run(self.assembler.pop_ready(math.inf))

    def finish(self) -> list[tuple[str, Any]]:
        return self._run(self.assembler.pop_ready(-1.0))  # what is left, oldest first

    def _run(self, batches) -> list[tuple[str, Any]]:
        out = []
        for batch in batches:
            e0 = self.assembler.epoch_start_sec
            try:
                _, msg = self._cd.detect_tick(self.detector, batch, (), self.frame_id, e0)
            except self._cd.DETECTOR_ERRORS:
                self.stats["failed_updates"] += 1
                continue
            self.stats["ticks"] += 1
            out.append(("/contacts", msg))
            try:
                angles = self._cd.joint_angles_msg(self.flexure_angles, batch, self.frame_id,
                                                   e0)
            except self._cd.INPUT_ERRORS:
                self.stats["rejected"] += 1
                continue
            if angles is not None:
                out.append(("/hand/joint_angles", angles))
        self.stats["forced"] = self.assembler.forced
        return out


class SpaceSweeperProcessor:
    """The space_sweeper node offline: same assembly, pairing, map update; snapshot at the end."""

    INPUTS: ClassVar[dict[str, str]] = {"/hand/joint_states": "encoders",
                                        "/arm/pose": "arm_pose", "/sim/tick": "tick"}

    def __init__(self, hand: str, params: dict | None = None) -> None:
        self._ss = ss
        p = {**_yaml_params(CONFIG / "space_sweeper.yaml", "space_sweeper"), **(params or {})}
        self.dims = int(p["dims"])
        self.frame_id = str(p["frame_id"])
        self.wait_ticks = int(p["contact_wait_ticks"])
        self.kin = kinematics_for(hand_info(hand), float(p["link_radius"]))
        vmin, vmax = (list(p[n])[: self.dims] for n in ("volume_min", "volume_max"))
        self.sweeper = SpaceSweeper(self.dims, vmin, vmax, float(p["min_node_size"]),
                                    float(p["contact_extent_threshold"]))
        self.assembler = TickAssembler({"encoders", "arm_pose"})
        self.batches: dict[int, Any] = {}
        self.contacts: dict[int, Any] = {}
        self.angles: list[tuple[float, Any]] = []
        self.q = None
        self.last_t = 0.0
        self.stats = {"updates": 0, "errors": 0}

    def process(self, topic: str, msg: Any, t_ns: int) -> list[tuple[str, Any]]:
        if topic in self.INPUTS:
            epoch = self.assembler.epoch
            self.assembler.add(self.INPUTS[topic], msg)
            if epoch is not None and self.assembler.epoch != epoch:
                self._start_epoch()
            for batch in self.assembler.pop_complete():
                self.batches[batch.tick] = batch
        elif topic == "/hand/joint_angles":
            s = joint_sample_from_msg(msg, self.assembler.epoch_start_sec)
            self.angles.append((s.t, s))
            del self.angles[:-20]
            return []
        elif topic == "/contacts":
            if self.assembler.epoch is None or int(msg.epoch) == self.assembler.epoch:
                self.contacts[int(msg.tick)] = msg
        else:
            return []
        self._map(self.wait_ticks)
        return []

    def _start_epoch(self) -> None:
        """A new scene: the map starts over, as in the node."""
        self.batches.clear()
        self.contacts.clear()
        self.angles.clear()
        self.q = None
        self.sweeper.reset()

    def finish(self) -> list[tuple[str, Any]]:
        self._map(0)  # the bag has ended: no ContactState is still coming
        return [("/map/snapshot", self._ss.snapshot_msg(self.sweeper, self.frame_id,
                                                        to_time(self.last_t)))]

    def _map(self, wait_ticks: int) -> None:
        for batch, contact in self._ss.ready_ticks(self.batches, self.contacts, wait_ticks):
            self.last_t = max(self.last_t, float(batch.t))
            try:
                self.q = self._ss.map_tick(self.sweeper, self.kin, self.dims, self.q, batch,
                                           contact, self.angles)
                self.stats["updates"] += 1
            except GraspNodesError:
                self.stats["errors"] += 1


def _yaml_params(path: Path, node: str) -> dict:
    """A node's ros__parameters from a config YAML, nested keys joined with dots."""
    doc = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    flat: dict = {}
    for key in (node, f"/**/{node}"):
        if doc.get(key):
            flat.update(flatten_ros_params({key: doc[key]}, key))
    return flat


# ---------------------------------------------------------------- bag -> bag


def bag_hand(path: str | Path, hand: str | None = None) -> str:
    """--hand, else the hand in the bag's grasp_run record; BagError if neither."""
    if hand:
        return hand
    name = BagReader(path, strict=True).run_metadata().get("hand", "")
    if not name:
        raise BagError(f"{path}: no 'hand' in the grasp_run metadata; pass --hand")
    return name


def reprocess_bag(src: str | Path, out: str | Path, hand: str | None = None,
                  options: WriterOptions | None = None, namespace: str = "") -> dict:
    """Contact detector (+ mapper, if the hand has a two-link finger) over `src` -> `out`.
    `namespace`: the recorded graph's (docs/design.md "Names"): its topics are read as
    /NS/hand/piezo ... and the outputs written as /NS/contacts ...; the processors work on the
    names without it (the stream keys).

    Returns {"hand", "inputs", "written": {topic: n}, "detector": stats, "mapper": stats}."""

    hand = bag_hand(src, hand)
    src_meta = BagReader(src, strict=True).run_metadata()
    params = _yaml_params(CONFIG / "contact_detector.yaml", "contact_detector")

    detector = ContactDetectorProcessor(hand, {k: v for k, v in params.items()
                                               if k in DEFAULT_PARAMS},
                                        str(params.get("frame_id", "palm")))
    processors: list[Any] = [detector]
    try:
        mapper = SpaceSweeperProcessor(hand)
        processors.append(mapper)
    except MapError:
        mapper = None  # no two-link finger to map: contacts only
    meta = {**src_meta, "hand": hand, "reprocessed_from": str(Path(src).resolve()),
            "reprocessed_with": "grasp bag reprocess", "reprocess_git_revision": git_revision()}
    ns = normalise_namespace(namespace)
    selection = TopicSelection(tuple(in_namespace(t, ns) for t in detector.input_topics))
    n_in = 0

    def counted():
        nonlocal n_in
        for topic, msg, t in bag_messages(src, selection):
            n_in += 1
            yield topic[len(ns):], msg, t  # the stream key: the name without the namespace

    store = typestore.decoding_store(list(OUT_TYPES.values()))

    def canonical(data: bytes) -> bytes:
        """Re-encode with rosbags: rclpy (Fast-CDR) leaves alignment padding uninitialised,
        which would make equal messages differ byte-wise."""
        msgdef = store.get_msgdef(current[0])
        value = msgdef.deserialize_cdr_le(memoryview(data)[4:], 0, msgdef.cls, store)[0]
        return bytes(store.serialize_cdr(value, current[0]))

    current = [""]
    written: dict[str, int] = {}
    with BagWriter(out, options, meta) as writer:
        for key, msg, t in reprocess(counted(), processors):
            if key not in OUT_TYPES:
                continue  # only the nodes' outputs (processors forward nothing else)
            current[0] = OUT_TYPES[key]
            topic = in_namespace(key, ns)
            if topic not in written:
                writer.add_topic(topic, OUT_TYPES[key])
                written[topic] = 0
            writer.write(topic, canonical(serialize_message(msg)), t)
            writer.flush_if_due()
            written[topic] += 1
    return {"hand": hand, "inputs": n_in, "written": written, "detector": detector.stats,
            "mapper": mapper.stats if mapper else None}
