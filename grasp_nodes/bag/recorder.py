"""ROS-free rosbag2 (MCAP storage, metadata version 9) writer and topic selection.

`BagWriter` takes already-serialized CDR messages (the recorder node subscribes with
raw=True) and writes them to `<bag>/<bag>_<n>.mcap` with every channel's full schema embedded,
QoS and type hash in the channel metadata, run metadata as MCAP metadata records, chunk
compression (zstd/lz4/none), split by size or duration, and a `metadata.yaml` that rosbag2
(`ros2 bag info`) and rosbags accept.

Crash safety: the open chunk is closed and the file flushed to the OS whenever it reaches
`chunk_size` and at every `flush_if_due()` a flush period after the last flush, and
metadata.yaml is rewritten at every flush, so a SIGKILLed recorder leaves every message older
than about one flush period readable. The writer's owner keeps that clock: the recorder node
calls `flush_if_due` on a timer (a quiet topic's last burst is flushed too), an offline writer
after its writes; `write` itself reads no clock (issue #17: the recorder's per-message path
within 5 % of the bare mcap writer). `grasp bag repair` restores the MCAP summary and exact
counts.
"""

from __future__ import annotations

import os
import re
import subprocess
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from mcap.writer import CompressionType, Writer

from grasp_nodes import __version__
from grasp_nodes.bag import typestore
from grasp_nodes.bag.errors import BagError, TopicFilterError
from grasp_nodes.core.yaml_load import safe_dump

ROSBAG2_VERSION = 9
RUN_METADATA_NAME = "grasp_run"
HIDDEN_TOPIC = re.compile(r"(^|/)_")
_COMPRESSION = {"none": CompressionType.NONE, "": CompressionType.NONE,
                "zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}
INT64_MAX = 2**63 - 1


# ---------------------------------------------------------------- topic selection


@dataclass(frozen=True)
class TopicSelection:
    """Which topics to record or play: exact names and/or a regex, minus an exclude regex.

    With neither names nor regex, every topic matches (`ros2 bag record -a`), except hidden
    topics (a name segment starting with '_') unless `include_hidden`.
    """

    topics: tuple[str, ...] = ()
    regex: str = ""
    exclude_regex: str = ""
    include_hidden: bool = False

    def __post_init__(self) -> None:
        for name in ("regex", "exclude_regex"):
            try:
                re.compile(getattr(self, name))
            except re.error as exc:
                flag = name.replace("_", "-")
                raise TopicFilterError(f"bad --{flag} {getattr(self, name)!r}: {exc}") from None
        for t in self.topics:
            if not t.startswith("/"):
                raise TopicFilterError(f"topic name {t!r} must be absolute (start with '/')")

    @property
    def selects_all(self) -> bool:
        return not self.topics and not self.regex

    def matches(self, topic: str) -> bool:
        if self.exclude_regex and re.search(self.exclude_regex, topic):
            return False
        if topic in self.topics:
            return True
        if self.regex:
            return re.search(self.regex, topic) is not None
        if self.selects_all:
            return self.include_hidden or not HIDDEN_TOPIC.search(topic)
        return False

    def filter(self, topics: Iterable[str]) -> list[str]:
        return [t for t in topics if self.matches(t)]


# ---------------------------------------------------------------- metadata.yaml


def duration_dict(ns: int) -> dict:
    ns = min(int(ns), INT64_MAX)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def default_qos() -> dict:
    """A v9 offered_qos_profiles entry with rclpy's default publisher QoS (reliable, depth 10)."""
    return {"history": "keep_last", "depth": 10, "reliability": "reliable",
            "durability": "volatile", "deadline": duration_dict(INT64_MAX),
            "lifespan": duration_dict(INT64_MAX), "liveliness": "automatic",
            "liveliness_lease_duration": duration_dict(INT64_MAX),
            "avoid_ros_namespace_conventions": False}


def qos_yaml(profiles: list[dict]) -> str:
    """The string form stored in an MCAP channel's `offered_qos_profiles` (as rosbag2 does)."""
    return safe_dump(profiles, default_flow_style=False, sort_keys=False)


@dataclass
class TopicInfo:
    name: str
    msgtype: str  # pkg/msg/Type
    qos: list[dict] = field(default_factory=list)
    type_hash: str = ""
    serialization_format: str = "cdr"
    count: int = 0


@dataclass
class FileInfo:
    path: str  # relative to the bag directory
    start_ns: int = 0
    end_ns: int = 0
    count: int = 0


def metadata_dict(topics: Iterable[TopicInfo], files: list[FileInfo],
                  custom_data: dict[str, str] | None = None) -> dict:
    """The `rosbag2_bagfile_information` document (version 9) for these topics and files."""
    used = [f for f in files if f.count] or files[:1]
    start = min((f.start_ns for f in used), default=0)
    end = max((f.end_ns for f in used), default=0)
    info = {
        "version": ROSBAG2_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": max(0, end - start)},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(f.count for f in files),
        "topics_with_message_count": [
            {"topic_metadata": {"name": t.name, "type": t.msgtype,
                                "serialization_format": t.serialization_format,
                                "offered_qos_profiles": t.qos,
                                "type_description_hash": t.type_hash},
             "message_count": t.count}
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f.path for f in files],
        "files": [{"path": f.path,
                   "starting_time": {"nanoseconds_since_epoch": f.start_ns},
                   "duration": {"nanoseconds": max(0, f.end_ns - f.start_ns)},
                   "message_count": f.count} for f in files],
        "custom_data": dict(custom_data or {}),
        "ros_distro": os.environ.get("ROS_DISTRO", "jazzy"),
    }
    return {"rosbag2_bagfile_information": info}


def write_metadata(bag_dir: Path, doc: dict) -> None:
    """Write metadata.yaml atomically (tmp + rename) so a crash never leaves half a file."""
    tmp = Path(bag_dir) / "metadata.yaml.tmp"
    tmp.write_text(safe_dump(doc, default_flow_style=False, sort_keys=False), "utf-8")
    tmp.replace(Path(bag_dir) / "metadata.yaml")


# ---------------------------------------------------------------- run metadata


def git_revision() -> str:
    """The project's git revision ('' outside a checkout); '+dirty' if files are modified."""
    root = Path(__file__).resolve().parents[2]
    try:
        rev = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=5)
        if rev.returncode != 0:
            return ""
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "-uno"],
                               capture_output=True, text=True, timeout=5)
        return rev.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return ""


def run_metadata(extra: dict | None = None) -> dict[str, str]:
    """Run metadata record: package version, git revision, start time, plus caller's keys.

    Callers add e.g. skill, object spec, offsets, seed, parameters (values are str()-ed;
    dicts/lists should be passed as JSON text).
    """
    meta = {"package": "grasp_nodes", "package_version": __version__,
            "git_revision": git_revision(), "recorded_at_unix_s": f"{time.time():.3f}",
            "hostname": os.uname().nodename}
    for k, v in (extra or {}).items():
        meta[str(k)] = v if isinstance(v, str) else str(v)
    return meta


# ---------------------------------------------------------------- the writer


@dataclass
class WriterOptions:
    compression: str = "zstd"  # zstd | lz4 | none (MCAP chunk compression)
    chunk_size: int = 512 * 1024  # bytes of uncompressed chunk before it is closed
    flush_period_s: float = 0.5  # close the open chunk and flush at least this often
    max_bag_size: int = 0  # bytes per file before splitting; 0 = never
    max_bag_duration_s: float = 0.0  # s of messages per file before splitting; 0 = never

    def __post_init__(self) -> None:
        if self.compression not in _COMPRESSION:
            raise BagError(f"unknown compression {self.compression!r} (zstd, lz4, none)")
        if self.chunk_size <= 0 or self.flush_period_s <= 0:
            raise BagError("chunk_size and flush_period_s must be > 0")
        if self.max_bag_size < 0 or self.max_bag_duration_s < 0:
            raise BagError("max_bag_size and max_bag_duration_s must be >= 0")


def check_output_path(path: Path) -> None:
    """A recorder writes only into a new (or empty) directory it names itself: never into an
    existing bag or file, never through a symlink (which could lead anywhere)."""
    text = str(path)
    if not text.strip() or any(ord(c) < 32 for c in text):
        raise BagError(f"output bag {text!r}: empty or contains a control character")
    if path.is_symlink():
        raise BagError(f"output bag {path} is a symlink; name a new directory")
    if path.exists() and (not path.is_dir() or any(path.iterdir())):
        raise BagError(f"output bag {path} already exists")


MCAP_TESTED = "1.6.0"  # the mcap-python whose Writer statistics BagWriter reads (requirements.lock)


def writer_statistics(writer: Writer):
    """The running statistics mcap-python's Writer keeps for its file's summary: message count,
    first/last log time, per-channel counts, updated on every add_message. BagWriter's metadata
    reads them instead of counting every message a second time (issue #17: that bookkeeping was
    most of write()'s cost over the bare writer). mcap-python has no public accessor, so this
    reads its private attribute; a BagError names the tested version if that ever moves
    (test_writer_bookkeeping holds the numbers exact)."""
    try:
        return writer._Writer__statistics
    except AttributeError as exc:
        raise BagError(f"this mcap-python's Writer keeps no running statistics where BagWriter "
                       f"reads them (tested with mcap {MCAP_TESTED})") from exc


class BagWriter:
    """Write serialized messages into a new rosbag2 MCAP bag directory."""

    def __init__(self, path: str | Path, options: WriterOptions | None = None,
                 metadata: dict[str, str] | None = None):
        self.path = Path(path)
        self.options = options or WriterOptions()
        check_output_path(self.path)
        self.path.mkdir(parents=True, exist_ok=True)
        self.run_metadata = dict(metadata) if metadata is not None else run_metadata()
        self.topics: dict[str, TopicInfo] = {}
        self.files: list[FileInfo] = []
        self._writer: Writer | None = None
        self._stream = None
        self._channels: dict[str, int] = {}  # topic -> channel id in the current file
        self._counts_at_open: dict[str, int] = {}  # topic -> its count when the file opened
        self._schemas: dict[str, int] = {}
        self._closed = False
        if self.options.max_bag_size or self.options.max_bag_duration_s:
            self.write = self._write_splitting  # only a splitting writer checks per message
        self._open_file()

    # -- topics and messages

    def add_topic(self, topic: str, msgtype: str, qos: list[dict] | None = None,
                  serialization_format: str = "cdr") -> None:
        """Declare a topic; its type must have an installed definition (UnknownTypeError)."""
        msgtype = typestore.normalize(msgtype)
        if topic in self.topics:
            if self.topics[topic].msgtype != msgtype:
                raise BagError(f"topic {topic} already recorded as {self.topics[topic].msgtype}")
            return
        typestore.full_schema(msgtype)  # raises UnknownTypeError before anything is written
        info = TopicInfo(topic, msgtype, list(qos) if qos else [default_qos()],
                         typestore.type_hash(msgtype), serialization_format)
        self.topics[topic] = info
        self._register(info)

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Append one serialized message (log time = receive time, ns since epoch)."""
        # the per-message path of every recorded topic (issue #17: within 5 % of the bare
        # mcap writer): one lookup, no clock, no test. Counts and time ranges are the mcap
        # writer's own statistics, read when metadata is written (_sync_file); the flush
        # clock is the owner's (flush_if_due)
        try:  # a try costs nothing in 3.11 until it raises
            channel = self._channels[topic]
        except KeyError:
            raise BagError(f"topic {topic} was not added before writing") from None
        self._add_message(channel, log_time_ns, data,
                          log_time_ns if publish_time_ns is None else publish_time_ns)

    def _write_splitting(self, topic: str, data: bytes, log_time_ns: int,
                         publish_time_ns: int | None = None) -> None:
        """`write` of a writer that splits by size or duration: the split check first."""
        if topic in self._channels and not self._closed:  # else write raises, nothing split
            self._maybe_split(log_time_ns)
        BagWriter.write(self, topic, data, log_time_ns, publish_time_ns)

    def flush_if_due(self) -> bool:
        """Flush if a flush period has passed since the last one and something was written
        since (an idle bag is not rewritten); True if it flushed. The owner calls this often:
        the recorder node on a timer, an offline writer after its writes."""
        now = time.monotonic()
        if now < self._next_flush:
            return False
        if self._stats.message_count == self._flushed_count:
            self._next_flush = now + self.options.flush_period_s
            return False
        self.flush()
        return True

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Add an MCAP metadata record (to the current file)."""
        self._writer.add_metadata(name, {str(k): str(v) for k, v in data.items()})

    def flush(self) -> None:
        """Close the open chunk, hand everything to the OS, refresh metadata.yaml."""
        self._writer.flush()
        self._flushed_count = self._stats.message_count  # of the open file
        self._next_flush = time.monotonic() + self.options.flush_period_s
        write_metadata(self.path, self.metadata())

    def metadata(self) -> dict:
        self._sync_file()
        return metadata_dict(self.topics.values(), self.files, self.run_metadata)

    @property
    def message_count(self) -> int:
        self._sync_file()
        return sum(f.count for f in self.files)

    def topic_count(self, topic: str) -> int:
        """Messages written on `topic` so far, all files (KeyError: not added)."""
        self._sync_file()
        return self.topics[topic].count

    def close(self) -> dict:
        """Finish the current file (summary + index) and write the final metadata.yaml."""
        if self._closed:
            return self.metadata()
        doc = self._finish_file()
        self._closed = True
        self._add_message = self._refuse_after_close
        write_metadata(self.path, doc)
        return doc

    def _refuse_after_close(self, *_args) -> None:
        raise BagError(f"bag {self.path} is closed; nothing more can be written to it")

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- files

    def _open_file(self) -> None:
        name = f"{self.path.name}_{len(self.files)}.mcap"
        self._stream = open(self.path / name, "wb")  # closed in _finish_file
        self._writer = Writer(self._stream, chunk_size=self.options.chunk_size,
                              compression=_COMPRESSION[self.options.compression])
        self._writer.start(profile="ros2", library=f"grasp_nodes {__version__} (mcap-python)")
        self._add_message = self._writer.add_message
        self._stats = writer_statistics(self._writer)
        self._file = FileInfo(name)
        self.files.append(self._file)
        self._channels.clear()
        self._counts_at_open.clear()
        self._schemas.clear()
        self._writer.add_metadata(RUN_METADATA_NAME, self.run_metadata)
        for info in self.topics.values():
            self._register(info)
        self.flush()  # the new file's header on disk and listed in metadata.yaml

    def _register(self, info: TopicInfo) -> None:
        sid = self._schemas.get(info.msgtype)
        if sid is None:
            sid = self._writer.register_schema(info.msgtype, "ros2msg",
                                               typestore.full_schema(info.msgtype).encode())
            self._schemas[info.msgtype] = sid
        meta = {"offered_qos_profiles": qos_yaml(info.qos), "topic_type_hash": info.type_hash}
        self._channels[info.name] = self._writer.register_channel(
            info.name, info.serialization_format, sid, meta)
        self._counts_at_open[info.name] = info.count

    def _sync_file(self) -> None:
        """The current file's count and time range and every topic's count, from the mcap
        writer's statistics (writer_statistics)."""
        f, stats = self._file, self._stats
        f.count = stats.message_count
        if f.count:
            f.start_ns, f.end_ns = stats.message_start_time, stats.message_end_time
        per_channel = stats.channel_message_counts
        for topic, channel in self._channels.items():
            self.topics[topic].count = self._counts_at_open[topic] + per_channel.get(channel, 0)

    def _finish_file(self) -> dict:
        """Write the file's summary and close it; returns the bag's metadata document."""
        doc = self.metadata()
        self._writer.add_metadata("rosbag2", {"serialized_metadata": safe_dump(
            doc["rosbag2_bagfile_information"], sort_keys=False)})
        self._writer.finish()
        self._stream.close()
        return doc

    def _maybe_split(self, log_time_ns: int) -> None:
        if not self._stats.message_count:  # nothing in this file yet
            return
        o = self.options
        too_big = o.max_bag_size and self._stream.tell() >= o.max_bag_size
        too_long = (o.max_bag_duration_s and (log_time_ns - self._stats.message_start_time)
                    >= o.max_bag_duration_s * 1e9)
        if too_big or too_long:
            self._finish_file()
            self._open_file()
