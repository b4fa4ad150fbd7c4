"""Start a graph: every node its own process (or all in one, composed), prefixed logs,
supervision (required / respawn) and a shutdown that leaves no process behind.

Each child runs in its own process group (new session), so a terminal's Ctrl-C reaches only
the launcher, which then stops the children in order: SIGINT to every group, SIGTERM after
`sigint_grace`, SIGKILL after `sigterm_grace`. On Linux children also get PR_SET_PDEATHSIG
(SIGTERM), so even a SIGKILLed launcher does not leave nodes running.
"""

from __future__ import annotations

import atexit
import ctypes
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import yaml

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.launch.environment import (
    PROJECT_ROOT,
    DomainClaim,
    child_env,
    claim_domain_id,
)
from grasp_nodes.launch.graph import GraphSpec, NodeSpec, load_graph
from grasp_nodes.launch.readiness import (
    GraphProbe,
    NodeDiedError,
    advancing_topics,
    describe_exit,
    wait_until_ready,
)

_ENTRY_RUNNER = (
    "import sys; from grasp_nodes.launch.component import run_entry; sys.exit(run_entry())"
)
_COMPOSED_RUNNER = "import sys; from grasp_nodes.launch.composed import main; sys.exit(main())"
_MONITOR_PERIOD_S = 0.05
_LOG_TAIL = 400  # lines kept per node for logs() and death reports
_PR_SET_PDEATHSIG = 1
try:
    _LIBC = ctypes.CDLL(None, use_errno=True) if sys.platform.startswith("linux") else None
except OSError:  # pragma: no cover - exotic libc
    _LIBC = None


def _child_preexec() -> None:
    """Runs in the child between fork and exec: die with the launcher."""
    if _LIBC is not None:
        _LIBC.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


def ros_args(spec: NodeSpec, inline_params: Path | None) -> list[str]:
    """The `--ros-args` tail for one node: name, namespace, param files, remaps."""
    args = ["-r", f"__node:={spec.name}"]
    if spec.namespace:
        args += ["-r", f"__ns:={spec.namespace}"]
    for path in spec.param_files:
        args += ["--params-file", str(path)]
    if inline_params is not None:
        args += ["--params-file", str(inline_params)]
    for src, dst in spec.remaps.items():
        args += ["-r", f"{src}:={dst}"]
    return args


def write_inline_params(spec: NodeSpec, directory: Path) -> Path | None:
    """A params file for the node's inline parameters (None if it has none)."""
    if not spec.parameters:
        return None
    path = directory / f"{spec.fqn.strip('/').replace('/', '__')}.params.yaml"
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": dict(spec.parameters)}}))
    return path


def process_command(spec: NodeSpec, args: list[str]) -> list[str]:
    """Command line that runs one node in its own process."""
    if spec.is_executable:
        exe = shutil.which(spec.entry) or spec.entry
        if not (os.path.isfile(exe) and os.access(exe, os.X_OK)):
            raise ConfigError(f"node {spec.name!r}: executable {spec.entry!r} not found")
        return [exe, "--ros-args", *args]
    return [sys.executable, "-c", _ENTRY_RUNNER, spec.entry, "--ros-args", *args]


@dataclass
class Child:
    """One supervised process (one node, or all nodes when composed)."""

    label: str
    nodes: tuple[NodeSpec, ...]
    cmd: list[str]
    required: bool
    respawn: bool = False
    respawn_delay: float = 1.0
    popen: subprocess.Popen | None = None
    pids: list[int] = field(default_factory=list)  # every pid this child ever had
    exits: list[int] = field(default_factory=list)
    respawn_at: float | None = None

    def alive(self) -> bool:
        return self.popen is not None and self.popen.poll() is None


class LogPrefixer:
    """Copies each child's stdout/stderr line by line to ours as '[label] line'."""

    def __init__(self, out: IO[str] | None, err: IO[str] | None) -> None:
        self._out = out
        self._err = err
        self._lock = threading.Lock()
        self._tails: dict[str, deque[str]] = {}
        self._threads: list[threading.Thread] = []

    def attach(self, label: str, stream: IO[bytes], is_err: bool) -> None:
        tail = self._tails.setdefault(label, deque(maxlen=_LOG_TAIL))
        thread = threading.Thread(
            target=self._pump, args=(label, stream, is_err, tail), daemon=True,
            name=f"log-{label}",
        )
        thread.start()
        self._threads.append(thread)

    def say(self, text: str, is_err: bool = True) -> None:
        self._write(f"[launch] {text}\n", is_err)

    def lines(self, label: str) -> list[str]:
        with self._lock:
            return list(self._tails.get(label, ()))

    def join(self, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        for thread in self._threads:
            thread.join(max(0.0, deadline - time.monotonic()))

    def _pump(self, label: str, stream: IO[bytes], is_err: bool, tail: deque[str]) -> None:
        with stream:
            for raw in iter(stream.readline, b""):
                line = raw.decode("utf-8", errors="replace").rstrip("\n")
                with self._lock:
                    tail.append(line)
                self._write(f"[{label}] {line}\n", is_err)

    def _write(self, text: str, is_err: bool) -> None:
        sink = self._err if is_err else self._out
        sink = sink if sink is not None else (sys.stderr if is_err else sys.stdout)
        with self._lock:
            try:
                sink.write(text)
                sink.flush()
            except (ValueError, OSError):  # sink closed during interpreter exit
                pass


class Running:
    """A started graph. Use through `launch(...)` (context manager) or `run(...)`."""

    def __init__(
        self,
        graph: GraphSpec,
        *,
        composed: bool = False,
        stdout: IO[str] | None = None,
        stderr: IO[str] | None = None,
        sigint_grace: float = 5.0,
        sigterm_grace: float = 2.0,
    ) -> None:
        self.graph = graph
        self.composed = composed
        self.sigint_grace = sigint_grace
        self.sigterm_grace = sigterm_grace
        self.log = LogPrefixer(stdout, stderr)
        self.failure: NodeDiedError | None = None
        self.children: list[Child] = []
        self._claim: DomainClaim | None = None
        self._tmp: Path | None = None
        self._env: dict[str, str] = {}
        self._probe: GraphProbe | None = None
        self._lock = threading.RLock()
        self._stopping = threading.Event()
        self._stopped = threading.Event()
        self.interrupted = threading.Event()  # set by run()'s signal handler: abandon waits
        self._monitor: threading.Thread | None = None
        self._started = False

    # ----------------------------------------------------------------- lifecycle
    @property
    def domain_id(self) -> int:
        if self._claim is None:
            raise RuntimeError("graph not started")
        return self._claim.id

    def start(self) -> Running:
        if self._started:
            raise RuntimeError("graph already started")
        self._started = True
        preferred = self.graph.domain_id
        if preferred is None and os.environ.get("ROS_DOMAIN_ID", "").isdigit():
            preferred = int(os.environ["ROS_DOMAIN_ID"])
        self._claim = claim_domain_id(preferred)
        self._env = child_env(self._claim.id, self.graph.env)
        self._tmp = Path(tempfile.mkdtemp(prefix="grasp_launch_"))
        atexit.register(self.stop)
        try:
            self.children = self._plan()
        except BaseException:
            self.stop()
            raise
        # One long-lived thread spawns (and respawns) every child: PR_SET_PDEATHSIG fires
        # when the *thread* that forked a child ends, so it must outlive the children.
        self._spawned = threading.Event()
        self._spawn_error: BaseException | None = None
        self._monitor = threading.Thread(target=self._supervise, daemon=True, name="launch-mon")
        self._monitor.start()
        self._spawned.wait()
        if self._spawn_error is not None:
            self.stop()
            raise self._spawn_error
        self.log.say(
            f"started {', '.join(c.label for c in self.children)} on ROS_DOMAIN_ID="
            f"{self._claim.id}" + (" (composed)" if self.composed else "")
        )
        return self

    def wait_ready(self, timeout: float = 30.0) -> None:
        """Block until every node, topic and service is visible and every `advancing` tick
        topic moved (ReadinessTimeoutError if not)."""
        if self._probe is None:
            self._probe = GraphProbe(self.domain_id, advancing_topics(self.graph.nodes))
        wait_until_ready(self.graph.nodes, self._probe.view, timeout, self._check_alive)

    def wait(self, timeout: float | None = None) -> int | None:
        """Block until the graph has stopped (a required node exited, or stop()); its code."""
        if not self._stopped.wait(timeout):
            return None
        return self.returncode

    @property
    def returncode(self) -> int | None:
        if not self._stopped.is_set():
            return None
        return 1 if self.failure is not None else 0

    def stop(self) -> int:
        """Stop every node (SIGINT, then SIGTERM, then SIGKILL) and clean up; the exit code."""
        with self._lock:
            if not self._stopped.is_set():
                self._stopping.set()
                self._terminate_all()
                self._cleanup()
                self._stopped.set()
        return self.returncode if self.returncode is not None else 0

    def __enter__(self) -> Running:
        if not self._started:
            self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ----------------------------------------------------------------- queries
    def pids(self) -> dict[str, int]:
        """Current pid of each live child, by label."""
        return {c.label: c.popen.pid for c in self.children if c.alive()}

    def all_pids(self) -> list[int]:
        """Every pid this graph has started (respawns included)."""
        return [pid for c in self.children for pid in c.pids]

    def child(self, label: str) -> Child:
        for c in self.children:
            if c.label == label or any(label in (n.name, n.fqn) for n in c.nodes):
                return c
        raise KeyError(f"no child {label!r}")

    def logs(self, label: str) -> list[str]:
        """Recent output lines of a child (label = node name, or 'composed')."""
        return self.log.lines(label)

    # ----------------------------------------------------------------- internals
    def _plan(self) -> list[Child]:
        assert self._tmp is not None
        args = {
            n.fqn: ros_args(n, write_inline_params(n, self._tmp)) for n in self.graph.nodes
        }
        if self.composed:
            spec_file = self._tmp / "composed.yaml"
            spec_file.write_text(yaml.safe_dump([
                {"name": n.name, "entry": n.entry, "ros_args": args[n.fqn]}
                for n in self.graph.nodes
            ]))
            cmd = [sys.executable, "-c", _COMPOSED_RUNNER, str(spec_file)]
            required = any(n.required for n in self.graph.nodes)
            return [Child("composed", self.graph.nodes, cmd, required)]
        return [
            Child(n.name if n.namespace == "" else n.fqn.strip("/"), (n,),
                  process_command(n, args[n.fqn]), n.required, n.respawn, n.respawn_delay)
            for n in self.graph.nodes
        ]

    def _spawn(self, child: Child) -> None:
        popen = subprocess.Popen(
            child.cmd, env=self._env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, start_new_session=True, preexec_fn=_child_preexec,
        )
        child.popen = popen
        child.pids.append(popen.pid)
        child.respawn_at = None
        assert popen.stdout is not None and popen.stderr is not None
        self.log.attach(child.label, popen.stdout, is_err=False)
        self.log.attach(child.label, popen.stderr, is_err=True)

    def _supervise(self) -> None:
        try:
            for child in self.children:
                self._spawn(child)
        except BaseException as exc:  # handed to start(), which stops and re-raises
            self._spawn_error = exc
        self._spawned.set()
        while not self._stopped.is_set():  # not _stopping: see start()
            for child in self.children:
                self._supervise_one(child)
            self._stopped.wait(_MONITOR_PERIOD_S)

    def _supervise_one(self, child: Child) -> None:
        with self._lock:
            if self._stopping.is_set() or child.popen is None:
                return
            now = time.monotonic()
            if child.respawn_at is not None:
                if now >= child.respawn_at:
                    self.log.say(f"respawning {child.label}")
                    self._spawn(child)
                return
            code = child.popen.poll()
            if code is None or len(child.exits) == len(child.pids):
                return
            child.exits.append(code)
            self.log.say(f"node {child.label!r} exited with {describe_exit(code)}")
            if child.respawn:
                child.respawn_at = now + child.respawn_delay
                return
            if not child.required:
                return
            if code != 0:
                self.failure = NodeDiedError(child.label, code, self._tail_detail(child))
                self.log.say(f"required {self.failure}; stopping the graph")
            else:
                self.log.say(f"required node {child.label!r} finished; stopping the graph")
        threading.Thread(target=self.stop, daemon=True, name="launch-stop").start()

    def _check_alive(self) -> None:
        if self.interrupted.is_set():
            raise KeyboardInterrupt("graph start interrupted")
        if self.failure is not None:
            raise self.failure
        for child in self.children:
            code = None if child.popen is None else child.popen.poll()
            if code is not None and not child.respawn:
                raise NodeDiedError(child.label, code, self._tail_detail(child))

    def _tail_detail(self, child: Child, n: int = 8) -> str:
        time.sleep(0.05)  # let the log pumps drain the last lines
        tail = self.log.lines(child.label)[-n:]
        return ("; last output:\n  " + "\n  ".join(tail)) if tail else ""

    def _terminate_all(self) -> None:
        for child in self.children:
            child.respawn_at = None
        for sig, grace in (
            (signal.SIGINT, self.sigint_grace),
            (signal.SIGTERM, self.sigterm_grace),
            (signal.SIGKILL, 5.0),
        ):
            alive = [c for c in self.children if c.alive()]
            if not alive:
                break
            for child in alive:
                _signal_group(child.popen.pid, sig)
            deadline = time.monotonic() + grace
            while any(c.alive() for c in alive) and time.monotonic() < deadline:
                time.sleep(0.02)
        for child in self.children:  # grandchildren left in a group whose leader exited
            if child.popen is not None:
                _signal_group(child.popen.pid, signal.SIGKILL)
                if len(child.exits) < len(child.pids):
                    child.exits.append(child.popen.wait())

    def _cleanup(self) -> None:
        atexit.unregister(self.stop)
        if self._probe is not None:
            self._probe.close()
            self._probe = None
        self.log.join(timeout=2.0)
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)
        if self._claim is not None:
            self._claim.release()


def _signal_group(pgid: int, sig: int) -> None:
    try:
        os.killpg(pgid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def _as_graph(graph: GraphSpec | str | os.PathLike | None) -> GraphSpec:
    if isinstance(graph, GraphSpec):
        return graph
    if graph is None:
        graph = PROJECT_ROOT / "config" / "graph.yaml"
    return load_graph(graph)


def launch(graph: GraphSpec | str | os.PathLike | None = None, **kwargs: Any) -> Running:
    """Start a graph; use as `with launch(g) as running: running.wait_ready(10)`.

    Keyword arguments go to `Running` (composed, stdout, stderr, sigint_grace, sigterm_grace).
    While the context is open, SIGTERM/SIGHUP to this process raise SystemExit so the graph
    is stopped on the way out (atexit covers a normal interpreter exit).
    """
    running = Running(_as_graph(graph), **kwargs)
    running.start()
    _install_exit_signals()
    return running


def _install_exit_signals() -> None:
    if threading.current_thread() is not threading.main_thread():
        return
    for sig in (signal.SIGTERM, signal.SIGHUP):
        if signal.getsignal(sig) == signal.SIG_DFL:
            signal.signal(sig, _raise_system_exit)


def _raise_system_exit(signum: int, _frame: Any) -> None:
    raise SystemExit(128 + signum)


def run(
    graph: GraphSpec | str | os.PathLike | None = None,
    *,
    composed: bool = False,
    ready_timeout: float = 60.0,
    on_ready: Callable[[Running], Callable[[], None] | None] | None = None,
    **kwargs: Any,
) -> int:
    """Start a graph and block until Ctrl-C/SIGTERM or a required node exits; the exit code.

    0 after a requested stop; 1 if a required node failed (its name and exit code are
    reported on stderr), if readiness timed out, or if a node died while starting.
    `on_ready(running)` runs once the graph is up (e.g. to start a recorder); the callable it
    returns, if any, runs first when the graph stops.
    """
    cleanup: Callable[[], None] | None = None
    running = Running(_as_graph(graph), composed=composed, **kwargs)
    stop_requested = threading.Event()

    def on_signal(signum: int, _frame: Any) -> None:
        stop_requested.set()
        running.interrupted.set()

    previous = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            previous[sig] = signal.signal(sig, on_signal)
    try:
        running.start()
        try:
            running.wait_ready(ready_timeout)
            running.log.say("graph ready")
            if on_ready is not None:
                cleanup = on_ready(running)
        except KeyboardInterrupt:
            pass
        except Exception as exc:  # readiness timeout or a node died while starting
            if not stop_requested.is_set():
                running.log.say(f"error: {exc}")
                running.stop()
                return 1
        while not stop_requested.is_set() and running.wait(0.2) is None:
            pass
        if cleanup is not None:
            cleanup()
            cleanup = None
        code = running.stop()
        if running.failure is not None:
            running.log.say(f"exit 1: {running.failure.args[0].splitlines()[0]}")
        return code
    finally:
        if cleanup is not None:
            cleanup()
        running.stop()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
