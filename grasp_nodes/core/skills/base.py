"""Grasping skills as explicit, ROS-free state machines (thesis §2.3, §5.4.3, §6.3).

A skill is driven one control tick at a time by a runner (`grasp_nodes.core.skills.runner`):
`start(request, hand, t)` once, then `tick(batch, contacts, t) -> ControlCmd` every tick until
`done`; `result` then holds a `SkillResult`. Skills see only the port types (SensorBatch,
HandInfo) and the contact detector's HandContactState, never simulation ground truth.

Parameters are declared per skill class (`PARAMS`: default, range, doc) and overridden per
request; unknown, non-finite or out-of-range overrides raise SkillError and change nothing.
`SKILLS` maps a skill name to its class; each class names the hands it runs on and its
template object (§6.2: a grasp skill is a template grasp plus the basin of objects around it).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from grasp_nodes.core.errors import SkillError
from grasp_nodes.core.hand_port import ArmCmd, ControlCmd, HandCmd, HandInfo, SensorBatch
from grasp_nodes.core.object_classes import class_for_skill

# "stalled": the graph's control ticks stopped under a running skill (the skill executor's
# wall-clock watchdog, docs/design.md "Epochs and ticks"); never reached in-process.
OUTCOMES = ("success", "missed", "pushed_away", "slipped", "ejected", "ambiguous_contact",
            "timeout", "aborted", "rejected", "refused", "stalled")
# Reachable palm poses [x, y, z, yaw]: the arm profiles' workspace in config/sim.yaml.
WORKSPACE_LO = np.array([-0.6, -0.6, 0.0, -math.pi])
WORKSPACE_HI = np.array([0.6, 0.6, 0.6, math.pi])


def _short(text: str, limit: int = 80) -> str:
    """A value for an error message: a request may carry kilobytes of it."""
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


@dataclass(frozen=True)
class Param:
    """A declared skill parameter: default and inclusive range."""

    default: float
    lo: float
    hi: float
    doc: str = ""

    def check(self, name: str, value: Any) -> float:
        if isinstance(value, bool):
            raise SkillError(f"parameter {name!r} must be a number, got {value!r}")
        try:
            v = float(value)
        except (TypeError, ValueError, OverflowError) as exc:  # OverflowError: int > 1e308
            raise SkillError(f"parameter {name!r} must be a number, got "
                             f"{_short(repr(value))}") from exc
        if not math.isfinite(v):
            raise SkillError(f"parameter {name!r} must be finite, got {value!r}")
        if not self.lo <= v <= self.hi:
            raise SkillError(f"parameter {name!r}={v} outside [{self.lo}, {self.hi}]")
        return v


@dataclass
class SkillRequest:
    """What to grasp. Empty (no target, no estimate) = ask perception for the estimate.

    target: the believed palm pose [x, y, z, yaw] (world) at which the skill's template grasp
    is made; each skill documents what that pose means for it (`target_from_estimate`).
    """

    target: tuple[float, float, float, float] | None = None
    estimate: Any = None  # grasp_nodes.core.perception.ObjectEstimate
    params: dict[str, float] = field(default_factory=dict)
    timeout_s: float | None = None

    @property
    def empty(self) -> bool:
        return self.target is None and self.estimate is None


@dataclass
class SkillResult:
    skill: str
    success: bool
    outcome: str
    reason: str = ""
    max_planar_force_n: float = float("nan")
    duration_s: float = 0.0
    final_contacts: tuple[str, ...] = ()
    state_trace: list[tuple[float, str]] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {
            "skill": self.skill, "success": bool(self.success), "outcome": self.outcome,
            "reason": self.reason, "max_planar_force_n": _json_float(self.max_planar_force_n),
            "duration_s": float(self.duration_s), "final_contacts": list(self.final_contacts),
            "state_trace": [[float(t), s] for t, s in self.state_trace],
            "extra": json_safe(self.extra),
        }


def _json_float(v: float) -> float | None:
    return float(v) if v is not None and math.isfinite(v) else None


def json_safe(value: Any) -> Any:
    """`value` as plain JSON types: numpy scalars/arrays unwrapped, tuples as lists, mapping
    keys as str, non-finite floats as None (a skill's `extra` nests all of these)."""
    if isinstance(value, Mapping):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return _json_float(float(value))
    if value is None or isinstance(value, str):
        return value
    return str(value)


SKILLS: dict[str, type[Skill]] = {}


def register(cls: type[Skill]) -> type[Skill]:
    """Class decorator: add a skill to `SKILLS` under `cls.name`."""
    if not cls.name or cls.name in SKILLS:
        raise SkillError(f"skill name {cls.name!r} empty or registered twice")
    SKILLS[cls.name] = cls
    return cls


def get_skill_class(name: str) -> type[Skill]:
    import grasp_nodes.core.skills  # noqa: F401 - registers every skill module

    try:
        return SKILLS[name]
    except KeyError:
        raise SkillError(f"unknown skill {name!r}; known: {', '.join(sorted(SKILLS))}") from None


def make_skill(name: str, params: Mapping[str, Any] | None = None) -> Skill:
    return get_skill_class(name)(params)


def validate_pose(target: Any, what: str = "target") -> np.ndarray:
    """A finite [x, y, z, yaw] inside the workspace, else SkillError."""
    try:
        pose = np.asarray(target, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise SkillError(f"{what} must be 4 numbers [x, y, z, yaw], got {target!r}") from exc
    if pose.size != 4:
        raise SkillError(f"{what} must be 4 numbers [x, y, z, yaw], got {target!r}")
    if not np.all(np.isfinite(pose)):
        raise SkillError(f"{what} must be finite, got {pose.tolist()}")
    if np.any(pose < WORKSPACE_LO) or np.any(pose > WORKSPACE_HI):
        raise SkillError(f"{what} {np.round(pose, 4).tolist()} outside the workspace "
                         f"{WORKSPACE_LO.tolist()} .. {WORKSPACE_HI.tolist()}")
    return pose


def palm_axes(hand: HandInfo, yaw: float) -> tuple[np.ndarray, np.ndarray]:
    """World directions of the palm normal (approach) and of palm x at arm yaw `yaw`.

    The palm normal is horizontal (palm +y, hand_port convention) unless the hand says it is
    mounted palm-down (`params["palm_normal"] == "down"`, the overhead approach of §5.4.1).
    """
    c, s = math.cos(yaw), math.sin(yaw)
    across = np.array([c, s, 0.0])
    if hand.params.get("palm_normal") == "down":
        return np.array([0.0, 0.0, -1.0]), across
    return np.array([-s, c, 0.0]), across


def pose_plus(pose: np.ndarray, d_xyz: np.ndarray) -> np.ndarray:
    out = np.array(pose, dtype=float)
    out[:3] += d_xyz
    return out


class Skill(ABC):
    """Base state machine. Subclasses implement `_begin` and one `_on_<state>` per state."""

    name: ClassVar[str] = ""
    hands: ClassVar[tuple[str, ...]] = ()
    template_object: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    PARAMS: ClassVar[dict[str, Param]] = {}
    COMMON: ClassVar[dict[str, Param]] = {
        "timeout_s": Param(60.0, 0.1, 3600.0, "give up after this long (s)"),
    }

    def __init__(self, params: Mapping[str, Any] | None = None) -> None:
        self.p = self.resolve_params(params or {})
        self.state = "idle"
        self.hand: HandInfo | None = None
        self.request: SkillRequest | None = None
        self.result: SkillResult | None = None
        self.t_start = 0.0
        self.t_state = 0.0
        self.trace: list[tuple[float, str]] = []
        self.extra: dict[str, Any] = {}
        self.target = np.zeros(4)
        self._last_contacts: tuple[str, ...] = ()

    # ------------------------------------------------------------------ parameters
    @classmethod
    def all_params(cls) -> dict[str, Param]:
        return {**cls.COMMON, **cls.PARAMS}

    @classmethod
    def resolve_params(cls, overrides: Mapping[str, Any],
                       base: Mapping[str, float] | None = None) -> dict[str, float]:
        """Defaults (or `base`) with checked overrides; SkillError on any bad one."""
        specs = cls.all_params()
        out = dict(base) if base is not None else {k: s.default for k, s in specs.items()}
        for key, value in overrides.items():
            if key not in specs:
                raise SkillError(f"skill {cls.name!r} has no parameter {key!r}; known: "
                                 f"{', '.join(sorted(specs))}")
            out[key] = specs[key].check(key, value)
        return out

    @classmethod
    def supports(cls, hand_name: str) -> bool:
        base = hand_name.removesuffix("_stiff")
        return any(base == h or base.startswith(h + "_") for h in cls.hands)

    def refusal(self, estimate: Any) -> str:
        """Why a perceived object is clearly outside this skill's object class
        (config/object_classes.yaml, §6.2), "" if it may be inside: refused, not tried."""
        cls = class_for_skill(self.name)
        admission = cls.admits(estimate) if cls is not None else None
        return admission.reason if admission is not None and not admission else ""

    def target_from_estimate(self, estimate: Any, hand: HandInfo) -> np.ndarray:
        """Palm pose for this skill's template grasp from a perception estimate."""
        raise SkillError(f"skill {self.name!r} cannot use a perception estimate")

    # ------------------------------------------------------------------ lifecycle
    def start(self, request: SkillRequest, hand: HandInfo, t: float) -> None:
        """Validate everything, then enter the first state (nothing changes on SkillError).
        An estimate clearly outside the skill's object class ends the skill at once with
        outcome "refused" (a result, not an error)."""
        if self.state != "idle":
            raise SkillError(f"skill {self.name!r} already started")
        if not self.supports(hand.name):
            raise SkillError(f"skill {self.name!r} runs on {list(self.hands)}, not {hand.name!r}")
        params = self.resolve_params(request.params, base=self.p)
        if request.timeout_s is not None:
            params["timeout_s"] = self.COMMON["timeout_s"].check("timeout_s", request.timeout_s)
        refusal = self.refusal(request.estimate) if request.estimate is not None else ""
        if refusal:
            self.p, self.hand, self.request = params, hand, request
            self.t_start = self.t_state = float(t)
            self.state = "refused"
            self.finish("refused", refusal, t)
            return
        if request.target is not None:
            target = validate_pose(request.target)
        elif request.estimate is not None:
            target = validate_pose(self.target_from_estimate(request.estimate, hand),
                                   "target from the estimate")
        else:
            raise SkillError(f"skill {self.name!r} needs a target or an object estimate")
        self.p, self.hand, self.request, self.target = params, hand, request, target
        self.t_start = self.t_state = float(t)
        self._begin(t)

    def tick(self, batch: SensorBatch, contacts: Any, t: float) -> ControlCmd:
        """One control tick of the state machine."""
        if self.state == "idle":
            raise SkillError(f"skill {self.name!r} ticked before start")
        self._last_contacts = tuple(contacts.in_contact()) if contacts is not None else ()
        if not self.done and t - self.t_start > self.p["timeout_s"]:
            self.finish("timeout", f"no result after {self.p['timeout_s']:.1f} s", t)
        if not self.done and contacts is not None and contacts.error_state == "ambiguous" \
                and self.abort_on_ambiguous(contacts, t):
            self.finish("ambiguous_contact", contacts.error_detail or "ambiguous contact", t)
        if self.done:
            return self.safe_cmd(batch.tick)
        arm, hand = getattr(self, f"_on_{self.state}")(batch, contacts, t)
        return ControlCmd(tick=batch.tick, arm=arm, hand=hand)

    def cancel(self, reason: str, t: float | None = None) -> None:
        if not self.done:
            self.finish("aborted", reason or "cancelled", self.t_state if t is None else t)

    @property
    def done(self) -> bool:
        return self.result is not None

    def abort_on_ambiguous(self, contacts, t: float) -> bool:
        """Whether a §2.3 truth-table 'ambiguous' error ends the skill (piezo skills)."""
        return False

    # ------------------------------------------------------------------ helpers
    def goto(self, state: str, t: float) -> None:
        self.state = state
        self.t_state = float(t)
        self.trace.append((float(t), state))

    def _begin(self, t: float) -> None:
        self.goto(self.first_state(), t)

    @abstractmethod
    def first_state(self) -> str: ...

    def elapsed(self, t: float) -> float:
        return t - self.t_state

    def finish(self, outcome: str, reason: str, t: float) -> None:
        if outcome not in OUTCOMES:
            raise SkillError(f"unknown outcome {outcome!r}")
        self.trace.append((float(t), outcome))
        self.result = SkillResult(
            skill=self.name, success=outcome == "success", outcome=outcome, reason=reason,
            duration_s=float(t - self.t_start), final_contacts=self._last_contacts,
            state_trace=list(self.trace), extra=dict(self.extra))

    def open_hand(self) -> HandCmd:
        """Command that opens the hand (no tension / servos at zero travel)."""
        return open_hand_cmd(self.hand) if self.hand is not None else HandCmd()

    def safe_cmd(self, tick: int) -> ControlCmd:
        """Stop the arm where it is and keep the hand as it is."""
        return ControlCmd(tick=tick, arm=ArmCmd("stop"), hand=HandCmd("hold"))


def open_hand_cmd(hand: HandInfo) -> HandCmd:
    if hand.actuator_mode == "tension":
        return HandCmd("tension", dict.fromkeys(hand.actuators, 0.0))
    return HandCmd("position", dict.fromkeys(hand.actuators, 0.0))


def hold_arm() -> ArmCmd:
    return ArmCmd("hold")
