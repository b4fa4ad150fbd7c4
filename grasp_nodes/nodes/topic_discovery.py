"""Topic discovery for the nodes that take whatever the graph publishes (recorder, viz relay).

One pass over the graph's topics yields each topic that is new to the caller, selected, has
exactly one type, has a publisher (its offered QoS is what the reader has to match, unknown
until someone publishes, so an unpublished topic is retried at the next pass) and a message
class in the typestore. A topic with several types or an unknown type is reported to the
caller's `skip` once; the caller records it so it is not looked at again.
"""

from __future__ import annotations

from collections.abc import Callable, Container, Iterator
from dataclasses import dataclass

from rclpy.node import Node
from rclpy.qos import QoSProfile

from grasp_nodes.bag import typestore
from grasp_nodes.bag.errors import UnknownTypeError


@dataclass(frozen=True)
class NewTopic:
    """A topic ready to subscribe to: its one type, message class and publishers' QoS."""

    name: str
    msgtype: str
    msg_class: type
    offered: list[QoSProfile]


def new_topics(node: Node, known: Container[str], selected: Callable[[str], bool],
               skip: Callable[[str, str], None]) -> Iterator[NewTopic]:
    """The topics of `node`'s graph not in `known` and `selected`, ready to subscribe to;
    `skip(topic, why)` for one that never can be (several types, no message class)."""
    for topic, types in node.get_topic_names_and_types():
        if topic in known or not selected(topic):
            continue
        if len(types) != 1:
            skip(topic, f"has several types {types}")
            continue
        publishers = node.get_publishers_info_by_topic(topic)
        if not publishers:
            continue  # QoS unknown until someone publishes; retried next pass
        try:
            msg_class = typestore.message_class(types[0])
        except UnknownTypeError as exc:
            skip(topic, str(exc))
            continue
        yield NewTopic(topic, types[0], msg_class, [p.qos_profile for p in publishers])
