"""The two-link compliant test finger of thesis §4.3.4 (Fig. 4.4), for exploration.

Two solid links joined by one compliant joint: the base link is held by the (planar) arm at
the flange, the distal link is sprung about the flange z axis (bending in the horizontal plane
of the planar workspace, both directions: tau = -k q - c qd). A joint-angle sensor reads the
angle across the joint (world encoder channel ``tf_joint``); §4.3.4 detects contact when that
deflection passes 15°. No actuator (``actuator_mode = "none"``).

Stiff variant (``test_finger_stiff``): the joint is locked (fixed joint), same geometry.
Names and numbers: config/hands/test_finger.yaml, read through the hand's description.
"""

from __future__ import annotations

import numpy as np
import pybullet as p

from grasp_nodes.core.hand_port import HandCmd
from sim_bridge.hands.base import SimHand


class ExplorationFinger(SimHand):
    base_name = "test_finger"
    __test__ = False  # not a pytest test class

    def __init__(self, params=None, stiff=False, rng=None, hand=None) -> None:
        super().__init__(params, stiff, rng, hand)
        self.k = self.description.mechanics
        base, distal = self.info().links  # the description's link names
        self._base, self._distal = base.name, distal.name
        self._joint = f"{self.fingers[0]}_joint"  # the sensed compliant joint (encoder channel)
        self._joints = [] if self.stiff else [self._joint]

    def joint_names(self) -> list[str]:
        return list(self._joints)

    def bind(self, client, body_id, joint_index, link_index) -> None:
        super().bind(client, body_id, joint_index, link_index)
        for name in (self._base, self._distal):
            p.changeDynamics(body_id, link_index[name], lateralFriction=self.k["friction"],
                             physicsClientId=client)

    def accept_command(self, cmd: HandCmd) -> None:
        """Nothing to actuate: the finger is passive."""

    def actuated_joints(self) -> list[str]:
        return list(self._joints)  # none when stiff

    def actuate(self, dt: float, states: tuple | list) -> list[float]:
        """The passive joint's spring-damper torque."""
        k, c = self.k["joint_k_nm_per_rad"], self.k["joint_damping_nms_per_rad"]
        return [float(-k * s[0] - c * s[1]) for s in states]

    def encoder_angles_from(self, positions: list[float]) -> np.ndarray:
        """Angle across the joint at the §4.3.4 sensor precision (0.5°)."""
        q = super().encoder_angles_from(positions)
        step = self.k["encoder_resolution_rad"]
        return np.round(q / step) * step
