"""Two tiny nodes for the launch tests, usable as `module:Class` and as `module:main`.

- Talker publishes grasp_interfaces/msg/SkillFeedback on `feedback` at `rate_hz` with
  `skill = <skill_name parameter>` and serves grasp_interfaces/srv/SetThreshold on
  `set_threshold` (accepts finite values, rejects NaN/inf), logging what it stored.
- Listener subscribes to `feedback`, logs what it hears and, after the first message, calls
  `set_threshold` once with (`threshold_name`, `threshold_value`) and logs the response.
- Ticker publishes grasp_interfaces/msg/SimTick on `sim/tick` at 20 Hz; its tick advances by
  `step` each time (0: a lockstep simulator holding tick 0 that nobody answers).
"""

from __future__ import annotations

import math

from grasp_interfaces.msg import SimTick, SkillFeedback
from grasp_interfaces.srv import SetThreshold
from rclpy.node import Node

from grasp_nodes.nodes.runtime import node_main


class Talker(Node):
    def __init__(self, **kwargs):
        super().__init__("talker", **kwargs)
        self.declare_parameter("rate_hz", 20.0)
        self.declare_parameter("skill_name", "talker")
        self.thresholds: dict[str, float] = {}
        self.count = 0
        self.pub = self.create_publisher(SkillFeedback, "feedback", 10)
        self.srv = self.create_service(SetThreshold, "set_threshold", self.on_set_threshold)
        period = 1.0 / float(self.get_parameter("rate_hz").value)
        self.timer = self.create_timer(period, self.on_timer)
        self.get_logger().info(f"talker up as {self.get_fully_qualified_name()}")

    def on_timer(self) -> None:
        msg = SkillFeedback()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.skill = str(self.get_parameter("skill_name").value)
        msg.state = f"count_{self.count}"
        msg.busy = True
        msg.elapsed_s = self.count / float(self.get_parameter("rate_hz").value)
        msg.detail = "from nodes_for_tests.Talker"
        self.pub.publish(msg)
        self.count += 1

    def on_set_threshold(self, request, response):
        if not math.isfinite(request.value):
            response.success = False
            response.message = f"rejected {request.name}={request.value}: not finite"
        else:
            self.thresholds[request.name] = request.value
            response.success = True
            response.message = f"stored {request.name}={request.value:g}"
        self.get_logger().info(f"set_threshold: {response.message}")
        return response


class Ticker(Node):
    def __init__(self, **kwargs):
        super().__init__("ticker", **kwargs)
        self.declare_parameter("step", 1)
        self.tick = 0
        self.pub = self.create_publisher(SimTick, "sim/tick", 10)
        self.timer = self.create_timer(0.05, self.on_timer)

    def on_timer(self) -> None:
        self.pub.publish(SimTick(tick=self.tick, epoch=0, lockstep=True))
        self.tick += int(self.get_parameter("step").value)


class Listener(Node):
    def __init__(self, **kwargs):
        super().__init__("listener", **kwargs)
        self.declare_parameter("threshold_name", "piezo_v")
        self.declare_parameter("threshold_value", 0.25)
        self.heard = 0
        self.sub = self.create_subscription(SkillFeedback, "feedback", self.on_feedback, 10)
        self.client = self.create_client(SetThreshold, "set_threshold")
        self.future = None

    def on_feedback(self, msg: SkillFeedback) -> None:
        self.heard += 1
        if self.heard <= 3:
            print(f"heard skill={msg.skill} state={msg.state}", flush=True)
        if self.future is None and self.client.service_is_ready():
            request = SetThreshold.Request()
            request.name = str(self.get_parameter("threshold_name").value)
            request.value = float(self.get_parameter("threshold_value").value)
            self.future = self.client.call_async(request)
            self.future.add_done_callback(self.on_response)

    def on_response(self, future) -> None:
        result = future.result()
        print(f"set_threshold response success={result.success} message={result.message}",
              flush=True)


talker_main = node_main(Talker)
listener_main = node_main(Listener)


def crashing_main() -> int:
    """A `module:main` node that fails at start, for the death-report tests."""
    print("crashing_main: giving up", flush=True)
    return 3


def stubborn_main() -> int:
    """A `module:main` that ignores SIGINT and SIGTERM, for the SIGKILL escalation test."""
    import signal
    import time

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    print("stubborn: ignoring SIGINT and SIGTERM", flush=True)
    while True:
        time.sleep(0.1)
