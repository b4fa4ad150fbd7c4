"""One grasp trial through the real node graph (`grasp trial --ros`).

The same plan as the in-process trial (grasp_nodes.experiments.trial.plan_trial): the graph
(sim_bridge in lockstep, contact_detector, space_sweeper, skill_executor, each its own
process) is launched with the planned scene; the trial is a call of /skills/<skill>; the
lab's judgement comes from /sim/judge (ground truth, shaking included). The skill executor
holds the simulator at tick 0 until the skill starts, so the skill sees the same ticks as an
in-process run and, in lockstep, the same trajectory.

`TrialSession` runs any number of trials back to back on ONE such graph: each trial loads its
plan's scene through /sim/load_scene (or, for the same scene again, /sim/reset), which starts
a new epoch (docs/design.md "Epochs and ticks") in which every node starts over as freshly
launched, so each trial gives the result a fresh graph gives.
"""

from __future__ import annotations

import json

from grasp_nodes.core.config_files import CONFIG_DIR
from grasp_nodes.core.errors import SkillError
from grasp_nodes.experiments.skill_client import SkillClient
from grasp_nodes.experiments.trial import TrialPlan, plan_trial, trial_record
from grasp_nodes.launch import GraphSpec, NodeSpec, launch
from grasp_nodes.launch.recording import GraphRecorder

CONFIG = CONFIG_DIR
READY_TIMEOUT_S = 90.0


def trial_graph(plan: TrialPlan, sweeper: bool = False, namespace: str = "") -> GraphSpec:
    """The default graph with the plan's scene; nodes wait for each other via lockstep. In
    `namespace` (and with it as their frame prefix) if given: SkillClient(..., namespace=)."""
    sim = {"hand": plan.hand, "object": plan.object_spec, "mount": plan.mount,
           "seed": plan.seed, "arm": plan.arm, "arm_start": list(plan.start),
           "pacing": "lockstep", "object_pose": [0.0, 0.0, 0.0]}
    ns = {"namespace": namespace}
    prefix = {"frame_prefix": namespace}
    nodes = [  # relative readiness names: in the nodes' namespace
        NodeSpec("sim_bridge", "sim_bridge.node:main", parameters={**sim, **prefix},
                 param_files=(CONFIG / "sim_bridge.yaml",), wait_topics=("sim/tick",), **ns),
        NodeSpec("contact_detector", "grasp_nodes.nodes.contact_detector_node:main",
                 parameters={"hand": plan.hand, **prefix},
                 param_files=(CONFIG / "contact_detector.yaml",), wait_topics=("contacts",),
                 **ns),
        NodeSpec("skill_executor", "grasp_nodes.nodes.skill_executor_node:main",
                 parameters={"hand": plan.hand, "answer_when_idle": False, **prefix},
                 param_files=(CONFIG / "skill_executor.yaml",),
                 wait_services=(f"skills/{plan.skill}",), **ns),
    ]
    if sweeper:
        nodes.append(NodeSpec("space_sweeper", "grasp_nodes.nodes.space_sweeper_node:main",
                              parameters={"hand": plan.hand, **prefix},
                              param_files=(CONFIG / "space_sweeper.yaml",), **ns))
    return GraphSpec(tuple(nodes))


def run_trial_ros(skill: str, object_spec: str, hand: str | None = None,
                  offset=(0.0, 0.0, 0.0), seed: int = 0, params: dict | None = None,
                  shake: bool | None = None, record: str | None = None,
                  timeout_s: float = 600.0, mount: str | None = None) -> dict:
    """Run one trial through the node graph; the same dict as run_trial (``mount``: as
    run_trial, "fixed" puts the object on the F/T mount, §5.4.4)."""
    plan = plan_trial(skill, object_spec, hand, offset, seed, params, shake, mount)
    with launch(trial_graph(plan)) as running:
        running.wait_ready(READY_TIMEOUT_S)
        recorder = None
        if record:
            recorder = GraphRecorder(record, running.domain_id, _run_metadata(plan),
                                     running.log.say)
            recorder.wait_recording()  # the held tick 0 is re-sent: nothing lost
        try:
            result, verdict = _call_skill_and_judge(plan, running, timeout_s)
        finally:
            if recorder is not None:
                recorder.stop()
    out = trial_record(plan, result, verdict, plan.shake and result["success"])
    out["path"] = "ros"
    if record:
        out["bag"] = str(record)
    return out


def _run_metadata(plan: TrialPlan) -> dict[str, str]:
    return {"skill": plan.skill, "object": plan.object_spec, "hand": plan.hand,
            "mount": plan.mount, "offsets": json.dumps(list(plan.offset)),
            "seed": str(plan.seed),
            "params": json.dumps(plan.params)}


def _call_skill_and_judge(plan: TrialPlan, running, timeout_s: float) -> tuple[dict, dict]:
    with SkillClient(running.domain_id, "grasp_trial_client") as client:
        return _skill_and_judge(plan, client, timeout_s)


def _skill_and_judge(plan: TrialPlan, client: SkillClient, timeout_s: float
                     ) -> tuple[dict, dict]:
    result = client.run(plan.skill, plan.target, plan.params, timeout_s)
    verdict = client.judge(result["outcome"], plan.shake and result["success"])
    return result, verdict


def _scene_of(plan: TrialPlan) -> tuple:
    return (plan.hand, plan.object_spec, plan.mount, plan.seed, plan.arm, plan.start)


class TrialSession:
    """Trials back to back on one running trial graph (`trial_graph`, any plan's): each
    `run(plan)` loads the plan's scene (`reset=True`: resets the scene the previous trial
    loaded, which must be the plan's), calls the skill and the judge; the same dict as
    run_trial_ros."""

    def __init__(self, client: SkillClient) -> None:
        self.client = client
        self._scene: tuple | None = None

    def run(self, plan: TrialPlan, timeout_s: float = 600.0, reset: bool = False) -> dict:
        scene = _scene_of(plan)
        if reset:
            if scene != self._scene:
                raise SkillError(f"reset would re-run {self._scene}, not the plan's {scene}")
            self.client.reset()
        else:
            self.client.load_scene(plan.hand, plan.object_spec, plan.mount, plan.seed,
                                   plan.arm, plan.start)
            self._scene = scene
        result, verdict = _skill_and_judge(plan, self.client, timeout_s)
        out = trial_record(plan, result, verdict, plan.shake and result["success"])
        out["path"] = "ros"
        return out
