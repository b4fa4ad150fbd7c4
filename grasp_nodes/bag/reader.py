"""ROS-free, damage-tolerant reader of rosbag2 MCAP bags (directories or single .mcap files).

Reads record by record with its own outer loop, so a truncated file yields everything up to its
last complete record, and a chunk that fails to decompress or its CRC is reported and skipped
without losing the chunks after it. Messages come out in log-time order (chunks are merged on
their start times). Decoding uses only the schemas embedded in the file (rosbags typestore).
"""

from __future__ import annotations

import heapq
import io
import re
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, DataEnd, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk

from grasp_nodes.bag import typestore
from grasp_nodes.bag.errors import BagNotFoundError, CorruptBagError, NotABagError
from grasp_nodes.bag.recorder import RUN_METADATA_NAME, TopicInfo, TopicSelection

MAGIC = b"\x89MCAP0\r\n"
_HEAD = struct.Struct("<BQ")


@dataclass
class BagMessage:
    topic: str
    msgtype: str
    log_time: int  # ns
    publish_time: int  # ns
    data: bytes


@dataclass
class FileReport:
    """What reading one .mcap found: complete or not, and every problem met."""

    path: Path
    complete: bool = False  # footer reached
    messages: int = 0
    chunks: int = 0
    bad_chunks: int = 0
    compression: set[str] = field(default_factory=set)
    issues: list[str] = field(default_factory=list)

    @property
    def damaged(self) -> bool:
        return bool(self.issues)


def _parse(cls, content: bytes, *args):
    return cls.read(ReadDataStream(io.BytesIO(content)), *args)


def iter_file_records(path: Path, report: FileReport) -> Iterator[object]:
    """Schema/Channel/Message/Metadata/Chunk records of one MCAP, tolerant of damage."""
    size = path.stat().st_size
    with open(path, "rb") as f:
        if f.read(8) != MAGIC:
            raise CorruptBagError(f"{path}: not an MCAP file (bad or missing magic)")
        data_end = False
        while True:
            offset = f.tell()
            head = f.read(9)
            if len(head) < 9:
                report.issues.append(f"{path.name}: truncated at byte {offset} (no footer)")
                return
            opcode, length = _HEAD.unpack(head)
            if length > size - offset - 9:
                report.issues.append(f"{path.name}: truncated record at byte {offset} "
                                     f"(opcode {opcode:#x}, {length} bytes announced)")
                return
            content = f.read(length)
            if opcode == Opcode.FOOTER:
                report.complete = True
                return
            if opcode == Opcode.DATA_END:
                data_end = True
                _parse(DataEnd, content)
                continue
            if data_end:  # summary section: repeats of schemas/channels, indexes, statistics
                continue
            try:
                if opcode == Opcode.CHUNK:
                    chunk = _parse(Chunk, content)
                    records = breakup_chunk(chunk, validate_crc=True)
                    report.chunks += 1
                    report.compression.add(chunk.compression or "none")
                    yield chunk
                    yield from records
                elif opcode == Opcode.SCHEMA:
                    yield _parse(Schema, content)
                elif opcode == Opcode.CHANNEL:
                    yield _parse(Channel, content)
                elif opcode == Opcode.MESSAGE:
                    yield _parse(Message, content, length)
                elif opcode == Opcode.METADATA:
                    yield _parse(Metadata, content)
            except Exception as exc:  # one bad record must not end the read
                if opcode == Opcode.CHUNK:
                    report.bad_chunks += 1
                report.issues.append(f"{path.name}: bad record (opcode {opcode:#x}) at byte "
                                     f"{offset} skipped: {type(exc).__name__}: {exc}")


def _natural_key(p: Path):
    return [int(s) if s.isdigit() else s for s in re.split(r"(\d+)", p.name)]


class BagReader:
    """Open a rosbag2 MCAP bag; `strict` raises CorruptBagError on any damage after a scan."""

    def __init__(self, path: str | Path, strict: bool = False):
        self.path = Path(path)
        self.strict = strict
        self.metadata_doc: dict | None = None
        self.issues: list[str] = []
        self.files = self._resolve()
        self._scan: dict | None = None

    # -- locating the files

    def _resolve(self) -> list[Path]:
        p = self.path
        if not p.exists():
            raise BagNotFoundError(f"bag {p} does not exist")
        if p.is_file():
            if p.name == "metadata.yaml":
                self.path = p = p.parent
            else:
                with open(p, "rb") as f:
                    if f.read(8) != MAGIC:
                        raise NotABagError(f"{p} is not a bag (not an MCAP file)")
                return [p]
        meta = p / "metadata.yaml"
        if meta.is_file():
            try:
                doc = yaml.safe_load(meta.read_text("utf-8"))
                info = doc["rosbag2_bagfile_information"]
            except (yaml.YAMLError, KeyError, TypeError) as exc:
                self.issues.append(f"metadata.yaml unreadable ({type(exc).__name__}); using *.mcap")
            else:
                self.metadata_doc = doc
                storage = info.get("storage_identifier", "mcap")
                if storage != "mcap":
                    raise NotABagError(f"bag {p} uses storage {storage!r}; only mcap is supported")
                files = [p / f for f in info.get("relative_file_paths", [])]
                missing = [f.name for f in files if not f.is_file()]
                if missing:
                    self.issues.append(f"files listed in metadata.yaml missing: {missing}")
                files = [f for f in files if f.is_file()]
                if files:
                    return files
        files = sorted(p.glob("*.mcap"), key=_natural_key)
        if not files:
            raise NotABagError(f"{p} is not a bag: no metadata.yaml with files and no *.mcap")
        return files

    # -- reading

    def _records(self, reports: list[FileReport]) -> Iterator[object]:
        for path in self.files:
            report = FileReport(path)
            reports.append(report)
            yield from iter_file_records(path, report)

    def messages(self, selection: TopicSelection | None = None, start_ns: int | None = None,
                 reports: list[FileReport] | None = None) -> Iterator[BagMessage]:
        """Messages in log-time order (ties in file order), optionally filtered."""
        reports = [] if reports is None else reports
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        wanted: dict[int, bool] = {}
        heap: list = []
        seq = 0
        file_index = -1
        for rec in self._records(reports):
            if len(reports) - 1 != file_index:  # ids are per file
                file_index = len(reports) - 1
                schemas, channels, wanted = {}, {}, {}
                while heap:  # files are consecutive in time
                    yield heapq.heappop(heap)[2]
            if isinstance(rec, Chunk):
                while heap and heap[0][0] < rec.message_start_time:
                    yield heapq.heappop(heap)[2]
            elif isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                channels[rec.id] = rec
                wanted[rec.id] = selection is None or selection.matches(rec.topic)
            elif isinstance(rec, Message):
                ch = channels.get(rec.channel_id)
                if ch is None:
                    reports[-1].issues.append(f"{reports[-1].path.name}: message on unknown "
                                              f"channel {rec.channel_id} skipped")
                    continue
                reports[-1].messages += 1
                if not wanted[rec.channel_id] or (start_ns is not None and rec.log_time < start_ns):
                    continue
                schema = schemas.get(ch.schema_id)
                msg = BagMessage(ch.topic, schema.name if schema else "", rec.log_time,
                                 rec.publish_time, bytes(rec.data))
                heapq.heappush(heap, (rec.log_time, seq, msg))
                seq += 1
                if len(heap) > 100_000:  # unindexed disorder: bound the memory
                    yield heapq.heappop(heap)[2]
        while heap:
            yield heapq.heappop(heap)[2]
        self.issues.extend(i for r in reports for i in r.issues)
        if self.strict and any(r.damaged for r in reports):
            raise CorruptBagError(f"bag {self.path} is damaged: {reports_summary(reports)}; "
                                  f"run `grasp bag repair {self.path}`")

    def scan(self) -> dict:
        """One pass over the bag: topics with counts and QoS, times, metadata, damage."""
        if self._scan is not None:
            return self._scan
        reports: list[FileReport] = []
        topics: dict[str, TopicInfo] = {}
        metadata: list[tuple[str, dict]] = []
        files: list[dict] = []
        start = end = None
        file_index, fstart, fend, fcount = -1, None, None, 0
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        embedded: dict[str, str] = {}

        def close_file():
            if file_index >= 0:
                files.append({"path": reports[file_index].path.name, "start_ns": fstart or 0,
                              "end_ns": fend or 0, "count": fcount})

        for rec in self._records(reports):
            if len(reports) - 1 != file_index:
                close_file()
                file_index, fstart, fend, fcount = len(reports) - 1, None, None, 0
                schemas, channels = {}, {}
            if isinstance(rec, Schema):
                schemas[rec.id] = rec
                embedded[rec.name] = rec.data.decode("utf-8", "replace")
            elif isinstance(rec, Channel):
                channels[rec.id] = rec
                if rec.topic not in topics:
                    schema = schemas.get(rec.schema_id)
                    topics[rec.topic] = TopicInfo(
                        rec.topic, schema.name if schema else "", channel_qos(rec.metadata),
                        rec.metadata.get("topic_type_hash", ""), rec.message_encoding)
            elif isinstance(rec, Metadata):
                metadata.append((rec.name, dict(rec.metadata)))
            elif isinstance(rec, Message):
                ch = channels.get(rec.channel_id)
                if ch is None:
                    reports[-1].issues.append(f"{reports[-1].path.name}: message on unknown "
                                              f"channel {rec.channel_id} skipped")
                    continue
                reports[-1].messages += 1
                topics[ch.topic].count += 1
                t = rec.log_time
                start = t if start is None else min(start, t)
                end = t if end is None else max(end, t)
                fstart = t if fstart is None else min(fstart, t)
                fend = t if fend is None else max(fend, t)
                fcount += 1
        close_file()
        self.issues.extend(i for r in reports for i in r.issues)
        self._scan = {"topics": topics, "metadata": metadata, "files": files,
                      "reports": reports, "start_ns": start or 0, "end_ns": end or 0,
                      "schemas": embedded}
        if self.strict and any(r.damaged for r in reports):
            raise CorruptBagError(f"bag {self.path} is damaged: {reports_summary(reports)}; "
                                  f"run `grasp bag repair {self.path}`")
        return self._scan

    def topics(self) -> dict[str, TopicInfo]:
        return self.scan()["topics"]

    def run_metadata(self) -> dict[str, str]:
        """The grasp_run metadata record (first one found), {} if none."""
        for name, data in self.scan()["metadata"]:
            if name == RUN_METADATA_NAME:
                return data
        return {}

    def decoder(self):
        """A function BagMessage -> decoded rosbags message, from the embedded schemas only."""
        store = typestore.decoding_store(schemas=self.scan()["schemas"])

        def decode(msg: BagMessage):
            # Not store.deserialize_cdr: it rejects the trailing alignment bytes that rclpy's
            # own serialize_message (Fast-CDR) leaves after empty sequences.
            data = memoryview(msg.data)
            if len(data) < 4 or bytes(data[:2]) not in (b"\x00\x00", b"\x00\x01"):
                raise CorruptBagError(f"{msg.topic}: not a CDR message")
            msgdef = store.get_msgdef(msg.msgtype)
            func = msgdef.deserialize_cdr_le if data[1] else msgdef.deserialize_cdr_be
            return func(data[4:], 0, msgdef.cls, store)[0]

        return decode


def channel_qos(meta: dict[str, str]) -> list[dict]:
    text = meta.get("offered_qos_profiles", "")
    try:
        value = yaml.safe_load(text) if text else []
    except yaml.YAMLError:
        return []
    return value if isinstance(value, list) else []


def reports_summary(reports: list[FileReport]) -> str:
    return "; ".join(r.issues[0] + (f" (+{len(r.issues) - 1} more)" if len(r.issues) > 1 else "")
                     for r in reports if r.issues)
