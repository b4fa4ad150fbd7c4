"""The hand/arm port: what any hand driver (simulated or real) delivers and accepts.

Skills, the contact detector and the mapper only ever see these types. The in-process
simulation (`sim_bridge.sim_port.SimHandPort`), the ROS adapters (`grasp_nodes.ros_conversions`)
and a real hardware driver all speak them, so nothing downstream knows which one it talks to.

Conventions: SI units (m, rad, N, s, V, Pa); world frame z up, table top at z = 0; the palm frame
has y along the palm normal (approach direction) and x across the palm (thesis Fig. 2.3).
Batched arrays are [n_samples, n_channels]; sample k of a batch is at t_first + k * period.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class LinkInfo:
    """One finger link (or the palm) and the sensors on it."""

    name: str  # e.g. "f0_proximal", "f0_distal", "palm"
    finger: str  # e.g. "f0"; "" for the palm
    index: int  # 0 = proximal, 1 = distal, -1 = palm
    length_m: float
    piezo_pad: str | None = None  # name of the piezofilm pad on this link, if any
    taxels: tuple[str, ...] = ()  # taxel names on this link, proximal to distal
    taxel_positions_m: tuple[float, ...] = ()  # taxel centres along the link from its base


@dataclass(frozen=True)
class HandInfo:
    """Static description of a hand: enough for skills and detectors to interpret sensors."""

    name: str  # "sdm", "ihy", "test_finger" (+ "_stiff")
    fingers: tuple[str, ...]
    links: tuple[LinkInfo, ...]
    actuators: tuple[str, ...]  # HandCommand actuator names
    actuator_mode: str  # "tension" (SDM tendon), "position" (i-HY servos), "none" (passive)
    encoder_joints: tuple[str, ...] = ()  # proximal joint encoders
    flexure_joints: tuple[str, ...] = ()  # joints with optical flexure sensors
    flexure_sensor_type: str = ""  # "phototransistor" | "fibre" | ""
    stiff: bool = False
    params: dict = field(default_factory=dict)  # hand-specific numbers (spring k, pulley r, ...)

    def link(self, name: str) -> LinkInfo:
        for link in self.links:
            if link.name == name:
                return link
        raise KeyError(f"hand {self.name!r} has no link {name!r}")


@dataclass
class SampleBatch:
    """A fixed-rate batch of samples of several named channels."""

    names: tuple[str, ...]
    t_first: float
    period: float
    data: np.ndarray  # [n_samples, len(names)]

    @property
    def n_samples(self) -> int:
        return int(self.data.shape[0])

    def times(self) -> np.ndarray:
        return self.t_first + self.period * np.arange(self.n_samples)


@dataclass
class JointSample:
    """One timestamped reading of named joints (encoders, servos)."""

    names: tuple[str, ...]
    t: float
    position: np.ndarray  # rad (encoders/servos) or m (tendon spool, if so named)
    effort: np.ndarray | None = None  # servo load (N*m) or tendon tension (N)


@dataclass
class SensorBatch:
    """Everything the hand and arm reported during one control tick."""

    tick: int
    t: float  # time at the end of the tick
    piezo: SampleBatch | None = None  # V per pad
    taxels: SampleBatch | None = None  # Pa per taxel (raw, offset included)
    flexure: SampleBatch | None = None  # V, channels named "<joint>/<k>"
    encoders: list[JointSample] = field(default_factory=list)  # proximal encoders, 200 Hz
    servos: list[JointSample] = field(default_factory=list)  # servo encoders + load, 20 Hz
    wrench: SampleBatch | None = None  # mount F/T: names fx,fy,fz,tx,ty,tz
    arm_pose: np.ndarray | None = None  # measured palm pose [x, y, z, yaw]
    arm_velocity: np.ndarray | None = None  # [vx, vy, vz, wyaw]
    # scene epoch (docs/design.md "Epochs and ticks"): a scene load or reset starts a new one
    # and restarts tick and t; always 0 in-process, where a port holds one scene
    epoch: int = 0


@dataclass
class ArmCmd:
    mode: str = "hold"  # "hold" | "position" | "stop"
    target: np.ndarray | None = None  # [x, y, z, yaw]
    max_speed: float = 0.0  # m/s, 0 = arm default


@dataclass
class HandCmd:
    mode: str = "hold"  # "hold" | "position" | "tension"
    setpoints: dict[str, float] = field(default_factory=dict)  # actuator name -> m or N
    preshape_rad: float = float("nan")  # NaN = unchanged


@dataclass
class ControlCmd:
    tick: int
    arm: ArmCmd = field(default_factory=ArmCmd)
    hand: HandCmd = field(default_factory=HandCmd)


class HandArmPort(Protocol):
    """The port a hand+arm driver implements. One call to `advance` = one control tick."""

    hand: HandInfo
    control_period: float  # s

    def read(self) -> SensorBatch:
        """Sensors gathered during the last tick."""
        ...

    def send(self, command: ControlCmd) -> None:
        """Commands to apply from now on."""
        ...

    def advance(self) -> None:
        """Let one control tick elapse (in simulation: step physics; on hardware: wait)."""
        ...

    def now(self) -> float:
        """Current time in s (sim time or robot clock)."""
        ...
