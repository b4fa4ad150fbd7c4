"""CPU per tick of the contact detector's calibrated flexure angles (/hand/joint_angles, ch. 3).

The i-HY's three distal fibre flexures, one FlexureSignals batch per 10 ms tick (8 channels
per joint, 10 samples, voltages that move the joints through ±0.5 rad of flexion and twist):
`FlexureAngles.angles` (the node's path: eq. 3.1 integrated once for every joint together)
against the per-joint baseline, each joint's `calibration.predict` as the node called it
before session 6, in the same process on the same batches. Both give the same angles (the
bench checks that too); the figure is CPU time (process_time) per tick.
"""

from __future__ import annotations

import time

import numpy as np

N_TICKS = 2000
SAMPLES = 10


def _batches(angles_model, rng: np.random.Generator) -> list:
    from grasp_nodes.core.hand_port import SampleBatch

    names = [f"{j}/{k}" for j in angles_model.joints for k in range(angles_model.n_channels)]
    out = []
    for k in range(N_TICKS):
        # pair voltages a, b with (a - b)/(a + b) = alpha in (-0.3, 0.3): a fibre flexure's
        # ratio range; the common level stays well above the no-light refusal
        alpha = 0.3 * np.sin(0.01 * k + rng.uniform(0, 2 * np.pi, (SAMPLES, len(names) // 2)))
        level = 2.0
        v = np.empty((SAMPLES, len(names)))
        v[:, 0::2], v[:, 1::2] = level * (1 + alpha), level * (1 - alpha)
        out.append(SampleBatch(tuple(names), 0.01 * k, 0.001, v))
    return out


def _per_joint(angles_model, batch) -> np.ndarray:
    last = np.asarray(batch.data, dtype=float)[-1]
    col = {n: i for i, n in enumerate(batch.names)}
    out = []
    for joint in angles_model.joints:
        idx = [col[f"{joint}/{k}"] for k in range(angles_model.n_channels)]
        out.append(float(angles_model.calibrations[joint].predict(last[idx])[0]))
    return np.array(out)


def _cpu_ms_per_tick(fn, batches) -> float:
    best = float("inf")
    for _ in range(3):  # best of three: the machine is shared
        t0 = time.process_time()
        for b in batches:
            fn(b)
        best = min(best, time.process_time() - t0)
    return 1e3 * best / len(batches)


def run() -> dict:
    from grasp_nodes.nodes.contact_detector_tick import FlexureAngles, resolve_hand

    model = FlexureAngles(resolve_hand("ihy"))
    batches = _batches(model, np.random.default_rng(0))
    worst = max(float(np.max(np.abs(model.angles(b)[1] - _per_joint(model, b))))
                for b in batches[:200])
    ours = _cpu_ms_per_tick(model.angles, batches)
    base = _cpu_ms_per_tick(lambda b: _per_joint(model, b), batches)
    return {"detector_tick.flexure_angles_cpu_ms": {
        "value": ours, "unit": "ms", "baseline": base, "ratio": ours / base,
        "note": f"i-HY, {len(model.joints)} fibre joints, {N_TICKS} ticks, best of 3; "
                f"baseline = per-joint calibration.predict (the node before session 6); "
                f"max |difference| {worst:.1e} rad"}}


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=1))
