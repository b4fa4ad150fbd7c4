"""The skill services live on a second node (runtime.BlockingServiceHost): the owner's name
remaps must reach them, its node-name / namespace remaps must not (issue 16)."""

import time

import launch_fixtures
import pytest

from grasp_nodes.nodes.runtime import service_remaps
from nodes.offline_executor import executor_node

ros_domain = launch_fixtures.ros_domain


@pytest.mark.unit
def test_only_name_remaps_for_the_owner_or_everyone_are_kept():
    args = ["prog", "--ros-args", "-r", "__node:=renamed", "-r", "/skills/a:=/x/a",
            "-p", "hand:=ihy", "-r", "skill_executor:/skills/cancel:=/x/cancel",
            "-r", "other_node:/skills/b:=/x/b", "-r", "__ns:=/robot", "--", "-r", "/q:=/w"]
    assert service_remaps(args, "skill_executor") == [
        "--ros-args", "-r", "/skills/a:=/x/a", "-r", "/skills/cancel:=/x/cancel"]
    assert service_remaps(["prog"], "skill_executor") == []


@pytest.mark.integration
def test_a_remapped_skill_service_is_served_under_its_new_name(ros_domain):
    with executor_node(ros_domain, use_global_arguments=False, cli_args=[
            "--ros-args", "-r", "/skills/surface_grasp:=/robot/surface_grasp",
            "-r", "__node:=my_executor"]) as node:
        host = node._service_host.node
        assert node.get_name() == "my_executor" and host.get_name() == "my_executor_services"
        names: set[str] = set()
        deadline = time.monotonic() + 10.0
        while "/robot/surface_grasp" not in names and time.monotonic() < deadline:
            names = {n for n, _ in host.get_service_names_and_types_by_node(
                host.get_name(), host.get_namespace())}
            time.sleep(0.1)
        assert "/robot/surface_grasp" in names
        assert "/skills/surface_grasp" not in names and "/skills/cancel" in names
