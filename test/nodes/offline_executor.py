"""A SkillExecutorNode in this process with no graph: its command publisher captured, for tests
that put ticks, contacts and a running skill in place as its callbacks would."""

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
def offline_executor(domain_id: int, parameters=()) -> Iterator:
    """The node on its own rclpy context (destroyed after), epoch 0, `parameters` set."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from grasp_nodes.nodes.skill_executor_node import SkillExecutorNode

    context = rclpy.Context()
    rclpy.init(args=[], context=context, domain_id=domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    n = SkillExecutorNode(context=context)
    try:
        n._cmd_pub = Capture()
        n._asm.epoch = 0
        if parameters:
            assert all(r.successful for r in n.set_parameters(list(parameters)))
        yield n
    finally:
        n.destroy_node()
        context.shutdown()
