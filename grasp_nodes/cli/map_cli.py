"""`grasp map --object SPEC [--dims 2|3] [--resolution M] [--seed N] --out DIR` (§4.3)."""

from __future__ import annotations

# Handlers import their machinery inside the function on purpose (start-up time: every
# `grasp` command registers all subcommands, and must not load rclpy, pybullet or numba
# for the ones it does not run).
import argparse
import json
import math

from grasp_nodes.core.errors import GraspNodesError


class MapCliError(GraspNodesError):
    """A mistake in how `grasp map` was called."""


def _resolution(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise MapCliError(f"--resolution must be a number of metres, got {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise MapCliError(f"--resolution must be a positive finite number of metres, got {text}")
    return value


def _import_pybullet_quietly() -> None:
    """pybullet prints its build banner on stderr at import: keep user errors one line."""
    import ctypes
    import os
    import sys

    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            import pybullet  # noqa: F401

            ctypes.CDLL(None).fflush(None)  # the banner sits in C stdio's buffer
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def cmd_map(args: argparse.Namespace) -> int:
    _import_pybullet_quietly()
    from sim_bridge.objects import parse_object_spec

    resolution = _resolution(args.resolution)
    if args.dims not in (2, 3):
        raise MapCliError(f"--dims must be 2 or 3, got {args.dims}")
    parse_object_spec(args.object)  # SpecError (one line, exit 2) before anything is built
    from grasp_nodes.experiments.mapping import explore

    if not 1 <= args.directions <= 72:
        raise MapCliError(f"--directions must be in 1..72, got {args.directions}")
    m = explore(args.object, dims=args.dims, resolution=resolution, seed=args.seed,
                out_dir=args.out, params={"n_directions": args.directions})
    err = m["error"]
    summary = {"out": str(args.out), "nodes": m["counts"]["nodes"],
               "contact_nodes": m["counts"]["CONTACT"], "error_max_m": err.get("max_m"),
               "outcome": m["run"]["skill"]["outcome"]}
    print(json.dumps(summary))
    return 0


def add_map_subcommands(subparsers) -> None:
    p = subparsers.add_parser(
        "map", help="explore an object with the compliant test finger and map it (§4.3)",
        description="Space-sweeping map of an object (thesis §4.3) explored in simulation by "
        "the two-link compliant test finger; writes contacts.csv, map.npz, metrics.json and "
        "map.png to --out.")
    p.add_argument("--object", required=True,
                   help="object spec: a primitive (box:x=0.06,y=0.04,z=0.15), a mesh "
                   "(mesh:path=FILE.obj|FILE.stl,scale=..), a compound or a catalog name")
    p.add_argument("--dims", type=int, default=2, choices=(2, 3), help="2 (quadtree) or 3")
    p.add_argument("--resolution", default="0.001", help="minimum node size in m (§4.3.4: 1 mm)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--directions", type=int, default=12,
                   help="approach directions around the object (default 12)")
    p.add_argument("--out", required=True, help="output directory")
    p.set_defaults(func=cmd_map)
