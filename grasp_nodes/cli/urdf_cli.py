"""`grasp urdf HAND`: the URDF of a described hand on its arm (what /robot_description carries).

The robot is `grasp_nodes.core.urdf.robot_model` of the hand's description
(config/hands/<hand>.yaml) on an arm profile of config/sim.yaml: the multibody the simulator
loads, so the printed file is the simulated robot.
"""

from __future__ import annotations

# The handler imports its machinery inside the function on purpose (start-up time: every
# `grasp` command registers this subcommand; the arm profiles are read by the simulator's
# config, which imports pybullet).
import argparse
import sys
from pathlib import Path


def add_urdf_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("urdf", help="print (or write) the URDF of a hand on its arm")
    p.add_argument("hand", help="hand name (config/hands/: sdm, ihy, test_finger; + _stiff)")
    p.add_argument("--arm", default=None,
                   help="arm profile of config/sim.yaml (default: the hand's own)")
    p.add_argument("--mounting", choices=("overhead", "side"), default=None,
                   help="i-HY mounting (default: the description's)")
    p.add_argument("--out", type=Path, default=None, help="write here instead of stdout")
    p.set_defaults(func=_urdf)


def _urdf(args: argparse.Namespace) -> int:
    from grasp_nodes.core.hand_description import load_hand_description, split_hand_name
    from grasp_nodes.core.urdf import robot_model
    from sim_bridge.arm import arm_geometry
    from sim_bridge.world import SimConfig

    base, stiff = split_hand_name(args.hand)
    overrides = {"mounting": args.mounting} if args.mounting else None
    description = load_hand_description(base, overrides)
    config = SimConfig.from_yaml()
    arm = config.arm_params(args.arm or config.arm or description.default_arm)
    text = robot_model(description, stiff, arm_geometry(arm)).to_xml()
    if args.out is None:
        sys.stdout.write(text)
    else:
        args.out.write_text(text)
        print(f"wrote {args.out} ({len(text)} bytes)", file=sys.stderr)
    return 0
