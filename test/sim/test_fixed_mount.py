"""The §2.4 fixed object mount: square peg on a 6-axis F/T sensor (0.1 N, 1 kHz, 20-median)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grasp_nodes.core.errors import ConfigError, SensorError
from sim_bridge.sensors.force_torque import (
    FORCE_RESOLUTION_N,
    MEDIAN_WINDOW,
    ForceTorqueSensorModel,
    MedianFilter,
    median_filter,
)

G = 9.81


@pytest.mark.unit
def test_sensor_model_quantizes_to_the_thesis_resolution():
    assert FORCE_RESOLUTION_N == 0.1 and MEDIAN_WINDOW == 20  # §2.4
    model = ForceTorqueSensorModel(rng=np.random.default_rng(1))
    assert model.period_s == pytest.approx(1e-3)  # 1 kHz
    reads = np.array([model.measure(np.array([1.234, -0.56, 3.0, 0.01, 0.0, 0.0]))
                      for _ in range(3000)])
    steps = reads[:, :3] / 0.1
    assert np.allclose(steps, np.round(steps), atol=1e-9)
    assert reads[:, :3].mean(axis=0) == pytest.approx([1.234, -0.56, 3.0], abs=0.01)
    noiseless = ForceTorqueSensorModel(noise_sigma_n=0, noise_sigma_nm=0)
    assert noiseless.measure(np.array([0.04, 0.06, -0.26, 0, 0, 0]))[:3] == pytest.approx(
        [0.0, 0.1, -0.3])
    with pytest.raises(SensorError):
        model.measure(np.array([np.nan, 0, 0, 0, 0, 0]))
    with pytest.raises(ConfigError):
        ForceTorqueSensorModel(resolution_n=-0.1)


@pytest.mark.unit
def test_median_filter_rejects_spikes():
    data = np.zeros((60, 6))
    data[30] = 50.0  # a one-sample spike
    data[40:] = 2.0  # a real step
    out = median_filter(data)
    assert np.abs(out[:40]).max() == 0.0
    assert out[-1] == pytest.approx(np.full(6, 2.0))
    stream = MedianFilter()
    streamed = np.array([stream.push(row) for row in data])
    assert np.array_equal(streamed, out)


# ----------------------------------------------------------------------------- physics


@pytest.fixture
def client():
    import pybullet as pb

    cid = pb.connect(pb.DIRECT)
    try:
        pb.setGravity(0, 0, -G, physicsClientId=cid)
        pb.setTimeStep(1e-3, physicsClientId=cid)
        yield cid
    finally:
        pb.disconnect(cid)


def _run(client, obj, steps, force=None, at=None, frame_force=None):
    """Step `steps` ms, applying a world-frame force at the object origin (+ offset `at`)."""
    import pybullet as pb

    reads = []
    for _ in range(steps):
        if force is not None:
            pos = np.array(pb.getBasePositionAndOrientation(obj.body_id,
                                                            physicsClientId=client)[0])
            point = pos + (np.zeros(3) if at is None else np.asarray(at))
            pb.applyExternalForce(obj.body_id, -1, list(force), point.tolist(), pb.WORLD_FRAME,
                                  physicsClientId=client)
        pb.stepSimulation(physicsClientId=client)
        reads.append(obj.mount.read_wrench())
    return median_filter(np.array(reads))  # §2.4 20-sample median


def _spawn(client, spec_text):
    from sim_bridge.objects import parse_object_spec, spawn_object

    return spawn_object(client, parse_object_spec(spec_text), "fixed", np.random.default_rng(3))


@pytest.mark.integration
def test_at_rest_the_tared_reading_is_zero(client):
    obj = _spawn(client, "pvc_tube")
    filt = _run(client, obj, 200)
    assert np.abs(filt[-100:, :3]).max() <= 0.1 + 1e-9  # within one resolution step
    assert not obj.mount.lifted_out()


@pytest.mark.integration
@pytest.mark.parametrize("yaw", [0.0, 0.7])
def test_planar_push_appears_on_the_sensor_and_the_object_holds(client, yaw):
    obj = _spawn(client, f"box:x=0.04,y=0.04,z=0.1,mass=0.3,px=0.1,py=0.05,yaw={yaw}")
    start = obj.pose()
    push = np.array([2.0, -1.5, 0.0])  # N, world frame
    filt = _run(client, obj, 300, force=push, at=(0, 0, 0.03))
    c, s = math.cos(yaw), math.sin(yaw)
    expected = np.array([c * push[0] + s * push[1], -s * push[0] + c * push[1]])  # mount frame
    assert filt[-100:, :2].mean(axis=0) == pytest.approx(expected, abs=0.1)
    assert abs(filt[-100:, 2].mean()) <= 0.1  # no vertical load from a planar push
    # Torque about the sensor origin (plate top, under the object): lever = 0.05 + 0.03 m.
    lever = 0.08
    assert filt[-100:, 4].mean() == pytest.approx(lever * expected[0], abs=0.01)
    assert filt[-100:, 3].mean() == pytest.approx(-lever * expected[1], abs=0.01)
    assert np.abs(obj.pose()[:2] - start[:2]).max() < 5e-4  # the peg holds the position
    assert abs(obj.pose()[5] - start[5]) < 1e-3  # and the yaw


@pytest.mark.integration
def test_push_by_a_contacting_body(client):
    import pybullet as pb

    obj = _spawn(client, "box:x=0.04,y=0.04,z=0.1,mass=0.3")
    col = pb.createCollisionShape(pb.GEOM_SPHERE, radius=0.02, physicsClientId=client)
    pusher = pb.createMultiBody(0.2, col, basePosition=[-0.041, 0.0, 0.05],
                                physicsClientId=client)
    pb.changeDynamics(pusher, -1, lateralFriction=0.0, physicsClientId=client)
    reads = []
    for _ in range(400):
        pb.applyExternalForce(pusher, -1, [3.0, 0, 0.2 * G], [-0.041, 0, 0.05], pb.WORLD_FRAME,
                              physicsClientId=client)  # 3 N towards +x, weight cancelled
        pb.stepSimulation(physicsClientId=client)
        reads.append(obj.mount.read_wrench())
    filt = median_filter(np.array(reads))
    contact = pb.getContactPoints(pusher, obj.body_id, physicsClientId=client)
    assert contact, "the pusher must touch the object"
    assert filt[-100:, 0].mean() == pytest.approx(3.0, abs=0.1)
    assert abs(filt[-100:, 1].mean()) <= 0.1


@pytest.mark.integration
def test_light_object_lifts_out_when_pulled_up(client):
    obj = _spawn(client, "tape_roll")  # light (0.1 kg)
    weight = obj.spec.mass * G
    held = _run(client, obj, 100, force=(0, 0, 0.5 * weight))
    assert not obj.mount.lifted_out()
    assert held[-50:, 2].mean() == pytest.approx(0.5 * weight, abs=0.1)  # load relieved
    x0, y0 = obj.pose()[:2]
    _run(client, obj, 300, force=(0, 0, 2.0 * weight))
    assert obj.mount.lifted_out()
    assert obj.pose()[2] > obj.spec.height_m / 2 + obj.mount.peg_depth_m
    assert np.hypot(obj.pose()[0] - x0, obj.pose()[1] - y0) < 1e-3  # straight up the peg
    empty = _run(client, obj, 50, force=(0, 0, 1.0 * weight))  # floating, off the mount
    assert empty[-20:, 2].mean() == pytest.approx(weight, abs=0.1)  # its weight is gone


@pytest.mark.integration
def test_pressing_down_loads_the_sensor(client):
    obj = _spawn(client, "wood_block")
    filt = _run(client, obj, 100, force=(0, 0, -4.0))
    assert filt[-50:, 2].mean() == pytest.approx(-4.0, abs=0.1)
    assert not obj.mount.lifted_out()


def _push_until_let_go(client, obj, rate_n_s: float, f_max: float, height: float = 0.0):
    """Ramp a +y world push at the object's origin (+ `height`) at `rate_n_s` up to `f_max`;
    return (push when the object let go (moved 2 mm or dislodged) or None, the F/T y reading
    (20-sample median) just before, the object's planar displacement at the end)."""
    import pybullet as pb

    _run(client, obj, 200)  # settle
    start = obj.pose()
    reads = []
    for k in range(int(f_max / rate_n_s * 1000)):
        f = rate_n_s * k / 1000
        x, y, z = pb.getBasePositionAndOrientation(obj.body_id, physicsClientId=client)[0]
        pb.applyExternalForce(obj.body_id, -1, [0.0, f, 0.0], [x, y, z + height],
                              pb.WORLD_FRAME, physicsClientId=client)
        pb.stepSimulation(physicsClientId=client)
        moved = float(np.hypot(*(obj.pose()[:2] - start[:2])))
        if moved > 0.002 or obj.mount.dislodged():
            return f, float(median_filter(np.array(reads))[-1, 1]), moved
        reads.append(obj.mount.read_wrench())
    return None, float(median_filter(np.array(reads))[-1, 1]), moved


@pytest.mark.integration
def test_the_peg_holds_any_grasp_force(client):
    """§2.4: the square peg fixes the object's planar position: a 200 N push (twice the
    feed-forward maxima of ch. 2) at the hand's height moves it by micrometres."""
    obj = _spawn(client, "pvc_tube")
    let_go, f_ft, moved = _push_until_let_go(client, obj, 100.0, 200.0)
    assert let_go is None and moved < 1e-4
    assert f_ft == pytest.approx(200.0, rel=0.01)  # all of it on the sensor
    assert not obj.mount.dislodged()


@pytest.mark.integration
@pytest.mark.parametrize(("spec", "height"), [
    ("pvc_tube", 0.0),  # at mid-height: slides at the plate friction
    ("box:x=0.089,y=0.038,z=0.15,mass=0.28", 0.0),  # §2.4 block, pushed on its wide face
    ("pvc_tube", 0.06),  # high up: tips over its base edge first
])
def test_a_seated_object_is_dislodged_by_the_force_friction_and_footprint_allow(
        client, spec, height):
    """§2.4: an unfixed object moves once the push beats "the force required to overcome
    friction and displace it": mu m g to slide (pybullet's pair mu = mu_obj x mu_plate), or
    m g b / h to tip over the base edge at half-depth b, push height h. Measured (session 9,
    0.25 N/s ramp): tube 0.31 N (mu m g 0.27), block 0.78 N (0.69), tube pushed 13.5 cm up
    0.22 N (tipping 0.19 N). The peg (above) holds 200 N."""
    from sim_bridge.objects import PLATE_MU, parse_object_spec, spawn_object

    s = parse_object_spec(spec)
    obj = spawn_object(client, s, "seated", np.random.default_rng(3))
    slide = s.mu * PLATE_MU * s.mass * G
    z_push = -s.z_extent()[0] + height  # object origin at mid-height
    dims = s.dims_dict
    half_depth = dims["y"] / 2 if s.shape == "box" else dims["r"]
    tip = s.mass * G * half_depth / z_push
    expected = min(slide, tip)
    let_go, f_ft, _ = _push_until_let_go(client, obj, 0.25, 4 * expected, height)
    print(f"{spec} pushed {height * 100:.0f} cm above its centre: let go at {let_go} N "
          f"(slide {slide:.2f} N, tip {tip:.2f} N); F/T y before it {f_ft:.2f} N")
    assert let_go is not None
    assert 0.9 * expected < let_go < 1.4 * expected
    assert f_ft == pytest.approx(let_go, abs=0.15)  # the sensor saw the push it held
    assert obj.mount.dislodged()


@pytest.mark.integration
def test_the_mount_reads_its_own_physics_client():
    """FixedMount passes the client id positionally to its per-step reads (issue #17): with
    another client connected first (id 0, its own object at another height), a mount on the
    second client tares, releases and reads from that client only."""
    import pybullet as pb

    decoy = pb.connect(pb.DIRECT)
    cid = pb.connect(pb.DIRECT)
    try:
        assert cid != decoy
        col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[0.05] * 3, physicsClientId=decoy)
        pb.createMultiBody(1.0, col, -1, [0, 0, 5.0], physicsClientId=decoy)
        pb.setGravity(0, 0, -G, physicsClientId=cid)
        pb.setTimeStep(1e-3, physicsClientId=cid)
        obj = _spawn(cid, "tape_roll")
        weight = obj.spec.mass * G
        rest = _run(cid, obj, 100)
        assert np.abs(rest[-50:, :3]).max() <= 0.1 + 1e-9
        assert not obj.mount.lifted_out()
        _run(cid, obj, 300, force=(0, 0, 2.0 * weight))
        assert obj.mount.lifted_out()
    finally:
        pb.disconnect(cid)
        pb.disconnect(decoy)


@pytest.mark.unit
def test_sensor_noise_drawn_ahead_is_the_same_noise():
    """FixedMount's sensor draws its noise ahead in blocks (issue #17): the same readings,
    batch for batch, as drawing it per call, also after a noise figure changes."""
    ahead = ForceTorqueSensorModel(rng=np.random.default_rng(4), draw_ahead=True)
    each = ForceTorqueSensorModel(rng=np.random.default_rng(4))
    rng = np.random.default_rng(2)
    for k in range(400):
        if k == 200:
            ahead.noise_sigma_n = each.noise_sigma_n = 0.2
        w = rng.normal(0.0, 3.0, (int(rng.integers(1, 30)), 6))
        assert ahead.measure_batch(w).tobytes() == each.measure_batch(w).tobytes()
    w = rng.normal(0.0, 3.0, 6)
    assert ahead.measure(w).tobytes() == each.measure(w).tobytes()
