"""A SkillExecutorNode in this process with no graph: on its own rclpy context (`executor_node`,
for tests of its names and remaps), or with its command publisher captured (`offline_executor`,
for tests that put ticks, contacts and a running skill in place as its callbacks would)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager


class Capture:
    """Stands in for a publisher: keeps what was published."""

    def __init__(self) -> None:
        self.msgs = []

    def publish(self, msg) -> None:
        self.msgs.append(msg)


@contextmanager
def executor_node(domain_id: int, **node_kwargs) -> Iterator:
    """A SkillExecutorNode(**node_kwargs) on its own rclpy context on `domain_id`; the node is
    destroyed and the context shut down after, also on failure."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from grasp_nodes.nodes.skill_executor_node import SkillExecutorNode

    context = rclpy.Context()
    rclpy.init(args=[], context=context, domain_id=domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    try:
        n = SkillExecutorNode(context=context, **node_kwargs)
        try:
            yield n
        finally:
            n.destroy_node()
    finally:
        context.shutdown()


@contextmanager
def offline_executor(domain_id: int, parameters=()) -> Iterator:
    """`executor_node` with its command publisher captured, epoch 0, `parameters` set."""
    with executor_node(domain_id) as n:
        n._cmd_pub = Capture()
        n._asm.epoch = 0
        if parameters:
            assert all(r.successful for r in n.set_parameters(list(parameters)))
        yield n
