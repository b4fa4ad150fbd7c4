"""A service callback bug is logged and answered as a failure (nodes.service_guard), so a
caller never waits on a request the node dropped."""

from __future__ import annotations

import time

import launch_fixtures
import pytest
from grasp_interfaces.srv import MapFile, RunSkill
from rcl_interfaces.srv import SetParameters
from std_srvs.srv import Trigger

from grasp_nodes.nodes.service_guard import _guarded, answer_every_request, failure_response

ros_domain = launch_fixtures.ros_domain


class Logger:
    def __init__(self) -> None:
        self.errors: list[str] = []

    def error(self, text: str) -> None:
        self.errors.append(text)


@pytest.mark.unit
def test_failure_response_fills_the_fields_each_type_has():
    t = failure_response(Trigger.Response(success=True), "internal error")
    assert (t.success, t.message) == (False, "internal error")
    r = failure_response(RunSkill.Response(accepted=True), "internal error")
    assert not r.accepted and r.result.outcome == "rejected"
    assert r.result.reason == "internal error" and not r.result.success
    assert failure_response(SetParameters.Response(), "x").results == []  # nothing to fill


@pytest.mark.unit
def test_a_raising_callback_is_answered_and_logged_and_a_good_one_untouched():
    logger = Logger()

    def buggy(request, response):
        return float(10**400)  # OverflowError: what a YAML integer once did to a skill param

    answer = _guarded(buggy, "/space_sweeper/save_map", logger)(
        MapFile.Request(path="m.npz"), MapFile.Response())
    assert not answer.success and "OverflowError" in answer.message
    assert len(logger.errors) == 1 and "Traceback" in logger.errors[0]

    def good(request, response):
        response.success, response.message = True, "ok"
        return response

    assert _guarded(good, "/x", logger)(Trigger.Request(), Trigger.Response()).success
    assert len(logger.errors) == 1


@pytest.mark.integration
def test_every_service_of_a_node_answers_despite_a_bug(ros_domain_probe):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    context = ros_domain_probe
    server = Node("guard_test_server", context=context)
    server.create_service(Trigger, "/guard_test/boom",
                          lambda req, resp: (_ for _ in ()).throw(RecursionError("deep")))
    assert answer_every_request(server) >= 1
    assert answer_every_request(server) == 0  # idempotent: already guarded
    client_node = Node("guard_test_client", context=context)
    client = client_node.create_client(Trigger, "/guard_test/boom")
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(server)
    executor.add_node(client_node)
    try:
        deadline = time.monotonic() + 10.0
        while not client.service_is_ready() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        future = client.call_async(Trigger.Request())
        while not future.done() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert future.done(), "the request was dropped"
        assert not future.result().success and "RecursionError" in future.result().message
    finally:
        executor.shutdown(timeout_sec=1.0)
        server.destroy_node()
        client_node.destroy_node()


@pytest.fixture
def ros_domain_probe(ros_domain):
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    context = rclpy.Context()
    rclpy.init(args=[], context=context, domain_id=ros_domain,
               signal_handler_options=SignalHandlerOptions.NO)
    try:
        yield context
    finally:
        context.shutdown()
