"""How every grasp_nodes process spins its nodes: the executor, the spin period, stopping.

The one `node_main`, the one executor factory (`make_executor`) and the one spin period
(`SPIN_PERIOD_S`) of the project live here, at the nodes level, so that node modules need
nothing from the tools layer (`grasp_nodes.launch` resolves entries and starts processes on top
of this module).

Executors: the EventsExecutor was measured here at ~3x less CPU per 1 kHz stream and ~5x the
saturation rate of the SingleThreadedExecutor (../shared/docs/ros2-on-pip.md). A node class
with NEEDS_MULTI_THREADED_EXECUTOR = True (the skill executor: its service calls last as long
as the skill) gets rclpy's MultiThreadedExecutor, since the wheels' EventsExecutor neither runs
callbacks concurrently nor supports coroutine services. The wheels' `EventsExecutor.spin()`
(and `spin_until_future_complete` without a timeout) never run callbacks and ignore SIGTERM, so
every loop here is `spin_once(timeout_sec=SPIN_PERIOD_S)`.

A node whose service calls last long (the skill executor: a RunSkill call lasts as long as the
skill) but whose subscriptions carry a real-time stream need not put everything on the
MultiThreadedExecutor: `BlockingServiceHost` gives its blocking services a node of their own,
spun by a MultiThreadedExecutor on a thread of their own, while the node itself (subscriptions,
timers, parameters) stays on the EventsExecutor. rclpy's MultiThreadedExecutor costs ~1 ms of
Python per message at 1,000 messages/s here: it rebuilds the wait set per batch and, with busy
mutually exclusive callbacks, busy-loops on the entities it may not run yet (measured:
bench/executor_intake.py, docs/status.md issue 16).

Node modules write, for their console script:

    class ContactDetectorNode(Node):
        def __init__(self, **kwargs):
            super().__init__("contact_detector", **kwargs)
    main = node_main(ContactDetectorNode)

which makes `module:main` a standard console script *and* composable (`main.node_class`).

Stopping (SIGINT/SIGTERM): rclpy's own signal handler shuts the context down at once, from the
signal, while a callback may be half way (its next publish fails with "publisher's context is
invalid"; KeyboardInterrupt lands inside whatever library runs). So rclpy is initialised
without its handlers and ours only set `stop_requested()`. The spin loop ends between two
callbacks, callbacks still running on worker threads finish (blocking services watch
`stop_requested()` and answer), and only then are the nodes destroyed and the context shut
down. A second signal while stopping ends the process at once (the launcher escalates
SIGINT -> SIGTERM -> SIGKILL).
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args

from grasp_nodes.dds import localhost_dds_env
from grasp_nodes.nodes.service_guard import answer_every_request

# Bounded wait per spin_once. spin_once returns as soon as work arrives, so this only bounds
# how late a stop request or a `done()` condition is noticed (and costs 20 idle wake-ups/s).
SPIN_PERIOD_S = 0.05
DRAIN_TIMEOUT_S = 3.0  # wait this long for running callbacks before destroying the nodes
MULTI_THREADED_WORKERS = 4
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_STOP = threading.Event()
_log = logging.getLogger("grasp_nodes.spin")


def stop_requested() -> bool:
    """True once this process got SIGINT/SIGTERM: long callbacks should return now."""
    return _STOP.is_set()


def _on_stop_signal(signum: int, _frame: Any) -> None:
    if _STOP.is_set():  # asked twice: end now, without unwinding through a callback
        for sig in STOP_SIGNALS:
            signal.signal(sig, signal.SIG_DFL)
        os.kill(os.getpid(), signum)
        return
    _STOP.set()


def install_stop_signals() -> bool:
    """Route SIGINT/SIGTERM to `stop_requested()` (main thread only; False elsewhere)."""
    if threading.current_thread() is not threading.main_thread():
        return False
    for sig in STOP_SIGNALS:
        signal.signal(sig, _on_stop_signal)
    return True


def is_node_class(obj: Any) -> bool:
    return isinstance(obj, type) and issubclass(obj, Node)


def make_executor(nodes: Sequence[Any] = (), context: Any = None) -> Any:
    """The project's executor for ``nodes``: one EventsExecutor (the cheap one), unless a node
    blocks in a callback by design (NEEDS_MULTI_THREADED_EXECUTOR); the SingleThreadedExecutor
    on an rclpy without the EventsExecutor. ``context``: rclpy's default when None."""
    if any(getattr(type(n), "NEEDS_MULTI_THREADED_EXECUTOR", False) for n in nodes):
        return MultiThreadedExecutor(num_threads=MULTI_THREADED_WORKERS, context=context)
    try:
        from rclpy.experimental import EventsExecutor  # optional: absent in older rclpy
    except ImportError:
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor(context=context)
    return EventsExecutor(context=context)


def service_remaps(args: Sequence[str], owner: str) -> list[str]:
    """The name remap rules (`-r FROM:=TO`) in the --ros-args sections of `args`, as ROS
    arguments for a second node of the owner's process: rules for the node name or namespace
    (`__node`, `__name`, `__ns`) and rules addressed to other nodes are left out, and an
    `owner:` prefix is dropped."""
    rules, in_ros, it = [], False, iter(args)
    for tok in it:
        if tok == "--ros-args":
            in_ros = True
        elif tok == "--":
            in_ros = False
        elif in_ros and tok in ("-r", "--remap"):
            rule = next(it, "")
            node, sep, rest = rule.partition(":")
            if sep and not rest.startswith("="):  # 'node:FROM:=TO'
                if node != owner:
                    continue
                rule = rest
            if ":=" in rule and not rule.startswith("__"):
                rules += ["-r", rule]
    return ["--ros-args", *rules] if rules else []


class BlockingServiceHost:
    """Long-running services of `owner` on a node of their own, `<owner>_services` in the
    owner's namespace, spun by a MultiThreadedExecutor on a thread of their own (see the module
    docstring): create the services on `.node`, then `start()`; `close()` from the owner's
    destroy_node. `ros_args` are the owner's ROS arguments (its cli_args, else the process'
    sys.argv): their name remaps apply to the host's services as to the owner's
    (`service_remaps`); node-name and namespace remaps do not (they would give the host the
    owner's name). The callbacks must return once `closing()` is true; every request is
    answered (`answer_every_request`)."""

    def __init__(self, owner: Node, workers: int = MULTI_THREADED_WORKERS,
                 ros_args: Sequence[str] | None = None) -> None:
        # no parameters of its own (the owner's are the node's): only the name remaps
        remaps = service_remaps(sys.argv if ros_args is None else ros_args, owner.get_name())
        self.node = Node(f"{owner.get_name()}_services", namespace=owner.get_namespace(),
                         context=owner.context, cli_args=remaps, use_global_arguments=False,
                         start_parameter_services=False)
        self._executor = MultiThreadedExecutor(num_threads=workers, context=owner.context)
        self._closing = threading.Event()
        self._thread = threading.Thread(target=self._spin, name=f"{self.node.get_name()}",
                                        daemon=True)

    def start(self) -> None:
        answer_every_request(self.node)
        self._executor.add_node(self.node)
        self._thread.start()

    def closing(self) -> bool:
        """True once close() began or the process got a stop signal."""
        return self._closing.is_set() or _STOP.is_set()

    def _spin(self) -> None:
        while not self.closing() and self.node.context.ok():
            try:
                self._executor.spin_once(timeout_sec=SPIN_PERIOD_S)
            except ExternalShutdownException:
                return
            except Exception:
                _log.exception("a service callback raised; the node keeps running")

    def close(self) -> None:
        """Stop spinning, let running callbacks return (DRAIN_TIMEOUT_S), destroy the node."""
        self._closing.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2 * SPIN_PERIOD_S + 1.0)
        if not wait_idle(self._executor, DRAIN_TIMEOUT_S):
            _log.warning("service callbacks still running after %.0f s; stopping anyway",
                         DRAIN_TIMEOUT_S)
        self._executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()


def wall_timer(node: Node, period_s: float, callback: Callable[[], Any], **kwargs: Any) -> Any:
    """A timer on the steady clock, for what must run whether or not ROS time moves.

    A node's own timers follow its ROS clock: with use_sim_time:=true that is the simulator's
    /clock, which stops when the simulator stalls (or has not started), and so would they.
    Watchdogs that must notice a stalled simulator (issue #16: the skill executor's tick
    watchdog, the contact detector's wall-time staleness) and the simulator's own stepping
    therefore run on this clock; timers that pace work in ROS time stay on the node's clock.
    """
    return node.create_timer(period_s, callback, clock=Clock(clock_type=ClockType.STEADY_TIME),
                             **kwargs)


def spin_until(executor: Any, done: Callable[[], bool], timeout_s: float | None = None) -> bool:
    """Spin in bounded steps until done() or timeout; True if done."""
    deadline = None if timeout_s is None else time.monotonic() + timeout_s
    while not done():
        if deadline is not None and time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=SPIN_PERIOD_S)
    return True


def spin_until_shutdown(executor: Any, context: Any = None) -> None:
    """Spin in bounded steps until a stop signal, rclpy.shutdown or Ctrl-C.

    A callback that raises is logged with its traceback and the node keeps serving: one bad
    message or request must not take a node down (the executors re-raise callback errors
    from spin_once)."""
    try:
        while rclpy.ok(context=context) and not _STOP.is_set():
            try:
                executor.spin_once(timeout_sec=SPIN_PERIOD_S)
            except (KeyboardInterrupt, ExternalShutdownException):
                raise
            except Exception:
                _log.exception("a callback raised; the node keeps running")
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


def wait_idle(executor: Any, timeout_s: float) -> bool:
    """Wait until no callback runs on an executor's worker threads (nobody spins, so none
    starts). rclpy 7.1's Executor.shutdown does not wait for them; the MultiThreadedExecutor
    keeps its running callbacks in `_futures` (other executors run callbacks in spin_once)."""
    deadline = time.monotonic() + timeout_s
    while any(not f.done() for f in list(getattr(executor, "_futures", ()))):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)
    return True


def spin_nodes(factories: Sequence[Callable[[], Any]], args: list[str] | None = None) -> int:
    """Init rclpy, build the nodes, spin them together on one executor, then stop in order:
    callbacks end, the nodes are destroyed, the context shuts down."""
    _STOP.clear()  # a new run (tests may spin nodes more than once in one process)
    install_stop_signals()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    nodes = []
    executor = None
    try:
        nodes = [make() for make in factories]
        executor = make_executor(nodes)
        for node in nodes:
            answer_every_request(node)  # a callback bug still answers the caller
            executor.add_node(node)
        spin_until_shutdown(executor)
    finally:
        _STOP.set()  # however the loop ended: blocking callbacks return now
        if executor is not None:
            if not wait_idle(executor, DRAIN_TIMEOUT_S):
                _log.warning("callbacks still running after %.0f s; stopping anyway",
                             DRAIN_TIMEOUT_S)
            executor.shutdown(timeout_sec=1.0)
        for node in nodes:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


def node_main(node_class: type) -> Callable[[list[str] | None], int]:
    """A console-script `main(args=None)` that spins one `node_class` until shutdown.

    Arguments before `--ros-args` are the node's own: only `--help` (which prints the node's
    docstring and its ROS usage) is accepted there.
    """

    def main(args: list[str] | None = None) -> int:
        argv = list(sys.argv if args is None else args)
        parser = argparse.ArgumentParser(
            prog=node_class.__name__, description=(node_class.__doc__ or "").strip(),
            epilog="ROS arguments follow --ros-args, e.g. --ros-args --params-file F.yaml "
            "-r __ns:=/hand -p name:=value")
        parser.parse_args(remove_ros_args(args=argv)[1:])
        localhost_dds_env()
        return spin_nodes([node_class], args=argv)

    main.node_class = node_class  # type: ignore[attr-defined]
    main.__doc__ = f"Run {node_class.__name__} until SIGINT/SIGTERM."
    return main


def matching_qos(offered: Sequence[QoSProfile], depth: int, *,
                 best_effort_unless_latched: bool = False) -> QoSProfile:
    """A subscription QoS compatible with every publisher (rosbag2's adaptive rule): reliable
    only if every publisher is, transient local only if every publisher is. A relay that must
    never hold the graph back (`best_effort_unless_latched`) is best effort except on latched
    topics, which need reliable + transient local to get their last message."""
    latched = bool(offered) and all(
        q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
    reliable = bool(offered) and all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
    if best_effort_unless_latched:
        reliable = reliable and latched
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)
