"""Record a launched graph: a bag_recorder process in the graph's domain, stopped first.

Used by `grasp launch --record DIR`, `grasp trial --ros --record DIR` and `grasp demo`.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

from grasp_nodes.core.errors import GraspNodesError
from grasp_nodes.core.ros_names import in_namespace
from grasp_nodes.launch.environment import child_env

STOP_GRACE_S = 15.0


class GraphRecorder:
    """One recorder process writing every topic of a running graph to `output`."""

    def __init__(self, output: str | Path, domain_id: int,
                 metadata: Mapping[str, str] | None = None, log=None) -> None:
        self.output = Path(output)
        cmd = [sys.executable, "-m", "grasp_nodes.nodes.recorder_node", "-o", str(self.output)]
        for key, value in (metadata or {}).items():
            cmd += ["--meta", f"{key}={value}"]
        self._log = log or (lambda line: print(line, flush=True))
        self.proc = subprocess.Popen(cmd, env=child_env(domain_id), stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True,
                                     start_new_session=True)
        self._lines: list[str] = []
        self._new_line = threading.Condition()
        self._reader = threading.Thread(target=self._drain, daemon=True)
        self._reader.start()
        self._log(f"[recorder] recording every topic to {self.output}")

    def _drain(self) -> None:
        for line in self.proc.stdout:
            with self._new_line:
                self._lines.append(line.rstrip("\n"))
                self._new_line.notify_all()

    def wait_recording(self, topics: Iterable[str] = ("/sim/tick", "/control/command",
                                                      "/contacts"),
                       timeout_s: float = 30.0, namespace: str = "",
                       delivered: Iterable[str] = ("/contacts",),
                       tick_topic: str | None = "/sim/tick") -> None:
        """Block until the recorder has subscribed `topics` (the graph's names, joined to its
        `namespace`; its "recording <topic>" lines), has been delivered a message on each of
        `delivered`, and is in step with `tick_topic`: a tick arrived and so did every topic
        it lists ("in step with" line).

        A subscribed reader only says the recorder matched the publisher; a delivered message
        says the publisher matched the recorder too (stop 27: a trial's tick 0 was lost in the
        gap). A lockstep simulator re-sends its held tick with its sensors, and the detector
        its answer, so this returns before the held tick is answered. Not covered: a topic
        nobody publishes while the graph waits (/control/command of an executor that does
        not answer when idle) cannot prove its match before the trial starts.
        """
        def ns(topic: str) -> str:
            return in_namespace(topic, namespace)

        wanted = [f"recording {ns(t)} " for t in topics]
        wanted += [f"receiving {ns(t)} " for t in delivered]
        if tick_topic is not None:
            wanted.append(f"in step with {ns(tick_topic)} ")
        deadline = time.monotonic() + timeout_s
        with self._new_line:
            while True:
                missing = [w for w in wanted if not any(w in line for line in self._lines)]
                if not missing:
                    return
                if self.proc.poll() is not None:
                    raise GraspNodesError("the recorder exited: " + " | ".join(self._lines[-5:]))
                left = deadline - time.monotonic()
                if left <= 0:
                    raise GraspNodesError(f"the recorder is not ready within {timeout_s:.0f} s:"
                                          f" no {[m.strip() for m in missing]} line")
                self._new_line.wait(min(left, 0.2))

    def stop(self) -> int:
        """SIGINT (the recorder closes the bag and prints its counts), then wait."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=STOP_GRACE_S)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._reader.join(timeout=5.0)
        for line in self._lines:
            self._log(f"[recorder] {line}")
        self._log(f"[recorder] bag: {self.output}")
        return self.proc.returncode


def recorder_on_ready(output: str | Path, metadata: Mapping[str, str] | None = None,
                      namespace: str = "") -> Callable:
    """An `on_ready` hook for `grasp_nodes.launch.run` that records the graph (in
    `namespace`) to `output`; every topic of the domain is recorded (rosbag2's --all)."""

    def on_ready(running) -> Callable[[], None]:
        recorder = GraphRecorder(output, running.domain_id, metadata, running.log.say)
        recorder.wait_recording(namespace=namespace)
        return recorder.stop

    return on_ready
