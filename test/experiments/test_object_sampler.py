"""Objects sampled from a class: deterministic, inside the class, loadable by the simulator."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from grasp_nodes.core.object_classes import load_object_classes
from grasp_nodes.experiments.object_sampler import sample_objects
from sim_bridge.objects import parse_object_spec

pytestmark = pytest.mark.unit
N = 20


@pytest.fixture(scope="module")
def catalog():
    return load_object_classes()


@pytest.fixture(scope="module")
def drawn(catalog, tmp_path_factory):
    cache = tmp_path_factory.mktemp("objects")
    return {name: sample_objects(cls, catalog.density_kg_m3, N, 3, cache)
            for name, cls in catalog.classes.items()}


def test_every_sample_is_inside_its_class(catalog, drawn):
    for name, objs in drawn.items():
        cls = catalog.classes[name]
        for o in objs:
            inside = cls.contains(o.width_m, o.length_m, o.height_m, o.mass_kg, o.mu,
                                  across=o.across_m, shape=o.kind)
            assert inside, (name, o.description, inside.reasons)
            assert cls.yaw.contains(o.yaw_rad) and o.length_m >= o.width_m
            assert catalog.density_kg_m3.lo * 0.99 <= o.mass_kg / volume(o) \
                <= catalog.density_kg_m3.hi * 1.01


def volume(o) -> float:
    spec = parse_object_spec(o.spec)
    if spec.shape == "mesh":
        return trimesh.load(spec.mesh_path, force="mesh").volume
    d = spec.dims_dict
    if spec.shape == "box":
        return d["x"] * d["y"] * d["z"]
    if spec.shape == "cylinder":
        return math.pi * d["r"] ** 2 * d["h"]
    if spec.shape == "sphere":
        return 4 / 3 * math.pi * d["r"] ** 3
    total = 0.0
    for part in spec.parts:
        p = dict(part.dims)
        total += (p["x"] * p["y"] * p["z"] if part.shape == "box" else
                  math.pi * (p["r_out"] ** 2 - p["r_in"] ** 2) * p["h"] if part.shape == "ring"
                  else math.pi * p["r"] ** 2 * p["h"])
    return total


def test_the_simulator_loads_every_sample_with_the_sampled_geometry(drawn):
    """The spec string carries the sampled mass, mu, yaw and height (z extent)."""
    for objs in drawn.values():
        for o in objs:
            spec = parse_object_spec(o.spec)
            assert spec.mass == pytest.approx(o.mass_kg) and spec.mu == pytest.approx(o.mu)
            assert spec.pose[3] == pytest.approx(o.yaw_rad)
            assert spec.height_m == pytest.approx(o.height_m, abs=1e-4), o.description
            if spec.shape == "mesh":
                mesh = trimesh.load(spec.mesh_path, force="mesh")
                assert mesh.is_watertight and mesh.is_convex
                ext = mesh.bounds[1] - mesh.bounds[0]
                assert ext == pytest.approx([o.length_m, o.width_m, o.height_m], abs=1e-6)


def test_shapes_are_stratified_and_compounds_come_from_the_class_list(catalog, drawn):
    for name, objs in drawn.items():
        cls = catalog.classes[name]
        k = len(cls.shapes)
        first = {o.kind.split(":")[0] for o in objs[:k]}
        assert first == set(cls.shapes), name  # every block of k objects: each shape once
        for o in objs:
            if o.kind.startswith("compound:"):
                assert o.kind.split(":")[1] in cls.compounds


def test_same_seed_same_objects_and_a_larger_n_only_appends(catalog, tmp_path):
    cls = catalog.classes["open_hand"]
    a = sample_objects(cls, catalog.density_kg_m3, 6, 11, tmp_path / "a")
    b = sample_objects(cls, catalog.density_kg_m3, 9, 11, tmp_path / "b")
    strip = lambda o: {k: v for k, v in o.to_dict().items() if k != "spec"}  # noqa: E731
    assert [strip(o) for o in a] == [strip(o) for o in b[:6]]
    # the generated files are the same bytes (content-named), only the directory differs
    for oa, ob in zip(a, b, strict=False):
        assert oa.spec.replace(str(tmp_path / "a"), "") == ob.spec.replace(str(tmp_path / "b"), "")
    c = sample_objects(cls, catalog.density_kg_m3, 6, 12, tmp_path / "c")
    assert [strip(o) for o in a] != [strip(o) for o in c]


def test_sdm_samples_fit_the_grasper_at_their_yaw(drawn):
    for o in drawn["sdm_grasper"]:
        spec = parse_object_spec(o.spec)
        if spec.shape == "box":  # the footprint's extent along world x at the sampled yaw
            c, s = abs(math.cos(o.yaw_rad)), abs(math.sin(o.yaw_rad))
            assert o.across_m == pytest.approx(o.length_m * c + o.width_m * s, abs=1e-9)
        assert o.across_m <= 0.10 + 1e-9


def test_sdm_masses_stay_below_the_friction_limit_of_their_mu(catalog, tmp_path):
    """The SDM payload is friction-limited (config/object_classes.yaml hands.sdm): mu is drawn
    before the mass and the mass up to min(0.5 kg, mu F_grip / g), in the object and in its
    spec, at the benchmark's seeds 11 and 13."""
    cls = catalog.classes["sdm_grasper"]
    grip = catalog.payloads[("sdm", "power")].friction_grip_n
    objs = [o for seed in (11, 13) for o in sample_objects(
        cls, catalog.density_kg_m3, 30, seed, tmp_path)]
    for o in objs:
        m_max = min(0.5, o.mu * grip / 9.81)
        assert o.mass_kg <= m_max + 1e-12, o.description
        assert parse_object_spec(o.spec).mass <= m_max + 1e-12, o.spec
    assert any(o.mu < 0.79 for o in objs)  # the limit binds below mu 0.79


# The i-HY classes' first 30 objects at seed 11, hashed before the SDM payload became
# friction-limited (session 12): the change must not move a single i-HY draw.
IHY_SEED11_N30 = {"surface": "1ac9b554bc260f8a", "pinch": "3cd5070237314be5",
                  "open_hand": "35f5358a79a11452", "fingerwalk": "6e4867b5ff5afb84"}


def test_the_ihy_classes_draw_exactly_the_objects_they_drew_before(catalog, tmp_path):
    import hashlib
    import json

    for name, digest in IHY_SEED11_N30.items():
        objs = sample_objects(catalog.classes[name], catalog.density_kg_m3, 30, 11, tmp_path)
        rows = [[o.kind, o.length_m, o.width_m, o.height_m, o.mass_kg, o.mu, o.yaw_rad,
                 round(o.across_m, 6), [list(p) for p in o.footprint_m]] for o in objs]
        assert hashlib.sha256(json.dumps(rows).encode()).hexdigest()[:16] == digest, name


def test_masses_span_the_class_log_uniformly(catalog, tmp_path):
    cls = catalog.classes["open_hand"]
    objs = sample_objects(cls, catalog.density_kg_m3, 60, 5, tmp_path)
    logm = np.log10([o.mass_kg for o in objs])
    assert logm.min() < math.log10(0.03) and logm.max() > math.log10(0.15)


@pytest.mark.parametrize("text, needle", [
    (None, "needs path=FILE.yaml"),
    ("shape: box\nx: 0.1\n", "must hold one mapping with shape: compound"),
    ("shape: compound\nmass: 0.1\nparts: [{shape: box, x: 0.1}]\n", "bad box part"),
    ("shape: compound\nparts: [[unclosed\n", "cannot read compound"),
])
def test_compound_files_that_are_not_compounds_are_spec_errors(tmp_path, text, needle):
    from grasp_nodes.core.errors import SpecError

    path = tmp_path / "c.yaml"
    if text is not None:
        path.write_text(text)
    spec = f"compound:path={path}" if text is not None else "compound:mass=0.1"
    with pytest.raises(SpecError) as err:
        parse_object_spec(spec)
    assert needle in str(err.value)


def test_the_true_surface_of_every_shape_honours_the_class_bounds(catalog, drawn):
    """Measured on the surface the simulator builds (trimesh, sim_bridge.object_geometry), not
    on the sampler's own numbers: meshes and compounds (L, T, rod, ring, stack) included. A
    134 x 96 mm mesh in a class whose width ends at 86 mm must not happen (issue #18)."""
    from sim_bridge.object_geometry import footprint

    for name, objs in drawn.items():
        cls = catalog.classes[name]
        for o in objs:
            lo, hi = footprint(parse_object_spec(o.spec)).bounds
            ext = hi - lo  # the object's own frame: length along x, width along y
            width, length = sorted(ext[:2])
            tol = 2e-4  # the 0.1 mm rounding of the spec plus faceting of round parts
            for what, v in (("width", width), ("length", length), ("height", ext[2])):
                r = cls.extent(what)
                assert r.lo - tol <= v <= r.hi + tol, (name, o.description, what, v)
            assert (length, width, ext[2]) == pytest.approx(
                (o.length_m, o.width_m, o.height_m), abs=tol), (name, o.description)
            hull = np.asarray(o.footprint_m)  # the hull the computed basins measure
            assert hull.max(axis=0) - hull.min(axis=0) == pytest.approx(
                [o.length_m, o.width_m], abs=tol), (name, o.description)
