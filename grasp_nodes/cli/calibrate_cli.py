"""`grasp calibrate-flexure`: fit flexure joint-angle calibrations (thesis ch. 3)."""

from __future__ import annotations

# The handler imports its machinery inside the function on purpose (start-up time: every
# `grasp` command registers this subcommand and must not load numpy for it).
import argparse


def add_calibrate_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("calibrate-flexure", add_help=False,
                       help="fit a flexure sensor calibration from a recorded (or simulated) "
                       "run and print Tables 3.1/3.2-style errors")
    p.set_defaults(func=_calibrate, pass_through=True, rest=[])


def _calibrate(args: argparse.Namespace) -> int:
    return calibrate_main(args.rest)


def calibrate_main(argv: list[str] | None = None) -> int:
    """``grasp calibrate-flexure``: fit from a recording (or a simulated run) and write YAML."""
    import numpy as np

    from grasp_nodes.core import flexure_calibration_tool as tool
    from grasp_nodes.core.errors import ConfigError

    ap = argparse.ArgumentParser(prog="grasp calibrate-flexure",
                                 description=tool.__doc__.split("\n")[0])
    ap.add_argument("--sensor", choices=tool.SENSOR_TYPES,
                    help="sensor type (else from recording)")
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--recording", help=".npz or .csv calibration run")
    src.add_argument("--simulate", type=int, metavar="N", help="simulate an N-sample run")
    ap.add_argument("--evaluate", help="held-out run for the table (with --simulate: simulated)")
    ap.add_argument("--seed", type=int, default=0, help="unit/noise seed for --simulate")
    ap.add_argument("--loading", default="pure_moment",
                    choices=("pure_moment", "string", "tip_load"),
                    help="with --simulate: pure_moment sweeps (default); string = the §3.2.2 "
                    "tip string of Table 3.1 (phototransistor); tip_load = uneven end rates "
                    "(fibre, Fig. 3.14)")
    ap.add_argument("--out", help="YAML to write (e.g. config/flexure_calibration.yaml)")
    ap.add_argument("--save-recording", help="with --simulate: also save the run (.npz/.csv)")
    args = ap.parse_args(argv)
    try:
        evaluation: tool.Recording | str | None = args.evaluate
        if args.simulate is not None:
            if args.sensor is None:
                ap.error("--simulate needs --sensor")
            # the simulated unit: importing sim_bridge loads pybullet, so only --simulate
            # does it (start-up time; a calibration from a recording needs no simulator)
            from sim_bridge.sensors.flexure_optics import create_flexure_model

            rng = np.random.default_rng(args.seed)
            model = create_flexure_model(args.sensor, rng=rng)
            recording: tool.Recording | str = tool.generate_calibration_run(
                model, args.simulate, rng, args.loading)
            if args.save_recording:
                recording.save(args.save_recording)
            if evaluation is None:
                evaluation = tool.generate_calibration_run(model, args.simulate, rng,
                                                           args.loading)
            loading = "" if args.loading == "pure_moment" else f" --loading {args.loading}"
            header = (
                f"Produced by: grasp calibrate-flexure --sensor {args.sensor} --simulate "
                f"{args.simulate} --seed {args.seed}{loading} (simulated unit of "
                "sim_bridge.sensors.flexure_optics, thesis ch. 3 sweeps)"
            )
        else:
            recording = args.recording
            header = f"Produced by: grasp calibrate-flexure --recording {args.recording}"
        tool.run_calibration(recording, args.sensor, args.out, evaluation, header, verbose=True)
    except ConfigError as exc:
        print(f"calibrate-flexure: {exc}")
        return 2
    return 0


