"""The main job (`make demo`, `grasp demo`): the whole simulated graph grasps an object.

Launches the default graph (config/graph.yaml: sim_bridge with the i-HY hand over the allen
wrench, contact_detector, space_sweeper, skill_executor), optionally records every topic to an
MCAP rosbag2, calls /skills/<skill> with an empty request — so the skill uses perception (the
overhead camera, §5.4.1) — asks the simulator's judge whether the object is held through 3 s
of shaking, prints the result and says where the bag is.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from grasp_nodes.core.config_files import CONFIG_DIR
from grasp_nodes.core.errors import GraspNodesError
from grasp_nodes.experiments.skill_client import SkillClient
from grasp_nodes.launch import launch
from grasp_nodes.launch.graph import load_graph
from grasp_nodes.launch.recording import GraphRecorder

DEFAULT_GRAPH = CONFIG_DIR / "graph.yaml"


def run_demo(skill: str = "surface_grasp", graph: str | Path | None = None,
             record: str | Path | None = None, timeout_s: float = 600.0,
             out=sys.stdout) -> dict:
    """Run the demo; returns {'skill': ..., 'result': {...}, 'judgement': {...}, 'bag': ...}."""
    if record is not None and Path(record).exists():
        raise GraspNodesError(f"--record {record}: already exists (choose a new directory)")
    spec = load_graph(graph or DEFAULT_GRAPH)
    say = _printer(out)
    say(f"launching the graph: {', '.join(n.name for n in spec.nodes)}")
    with launch(spec) as running:
        running.wait_ready(180.0)
        say(f"graph ready on ROS_DOMAIN_ID={running.domain_id}")
        recorder = None
        if record is not None:
            recorder = GraphRecorder(record, running.domain_id,
                                     {"command": "grasp demo", "skill": skill}, running.log.say)
            recorder.wait_recording()  # the held tick 0 is re-sent: nothing lost
        try:
            result, judgement = _run(skill, running.domain_id, timeout_s, say)
        finally:
            if recorder is not None:
                recorder.stop()
    _report(skill, result, judgement, record, say)
    return {"skill": skill, "result": result, "judgement": judgement,
            "bag": str(record) if record else None}


def _printer(out):
    def say(line: str) -> None:
        print(f"[demo] {line}", file=out, flush=True)

    return say


def _run(skill: str, domain_id: int, timeout_s: float, say) -> tuple[dict, dict]:
    with SkillClient(domain_id, "grasp_demo") as client:
        say(f"calling /skills/{skill} with an empty request (perception picks the target)")
        result = client.run(skill, timeout_s=timeout_s)
        say(f"skill finished: {result['outcome']} ({result['reason']}); "
            "asking the lab's judge (3 s shake)")
        return result, client.judge(result["outcome"], shake=bool(result["success"]))


def _report(skill: str, result: dict, judgement: dict, record, say) -> None:
    held = bool(result["success"]) and bool(judgement.get("success"))
    force = result.get("max_planar_force_n")
    say("=" * 60)
    say(f"{skill}: {'SUCCESS' if held else 'FAILURE'}")
    say(f"  skill outcome : {result['outcome']} — {result['reason']}")
    say(f"  lab judgement : {judgement.get('outcome')} — {judgement.get('reason')} "
        f"(object rose {judgement.get('rise_m', math.nan) * 1000:.0f} mm, "
        f"{'shaken 3 s' if judgement.get('shaken') else 'not shaken'})")
    say(f"  duration      : {result['duration_s']:.2f} s of simulated time")
    if force is not None:
        say(f"  max planar force on the mount: {force:.2f} N")
    say(f"  states        : {' -> '.join(s for _, s in result['state_trace'])}")
    say(f"  final contacts: {', '.join(result['final_contacts']) or 'none'}")
    if record:
        say(f"  bag           : {record}  (grasp bag info {record})")
    say("=" * 60)
