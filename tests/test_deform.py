"""Mean value and Green coordinates, bindings (o3dcage.deform): the properties that make them coordinates."""
from __future__ import annotations

import numpy as np
import pytest

import o3dcage
from o3dcage.coarse.build import build_coarse_cage
from o3dcage.config import SectionsConfig
from o3dcage.deform import Binding, bind, green_weights, load, mvc_weights, unit_normals
from o3dcage.deform.cage_check import cage_hash
from o3dcage.errors import ConfigError, InvalidMeshError
from o3dcage.sections.cut import cut_sections
from o3dcage.testing.analytic_shapes import box_arrays, star
from o3dcage.testing.cages import star_cage, star_cage_points, winding_numbers
from o3dcage.testing.synth_cases import l_case, star_case

TOL = 1e-9


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _assert_coordinates(v: np.ndarray, f: np.ndarray, p: np.ndarray) -> None:
    """Partition of unity and linear precision of both coordinate kinds at points p inside (v, f)."""
    w = mvc_weights(v, f, p)
    assert np.abs(w.sum(axis=1) - 1.0).max() < TOL
    assert np.abs(w @ v - p).max() < TOL
    phi, psi = green_weights(v, f, p)
    assert np.abs(phi.sum(axis=1) - 1.0).max() < TOL
    assert np.abs(phi @ v + psi @ unit_normals(v, f) - p).max() < TOL


def _inside_points(v: np.ndarray, f: np.ndarray, count: int, seed: int) -> np.ndarray:
    """Random points of the cage's bounding box with winding number 1 (an independent solid-angle sum)."""
    rng = np.random.default_rng(seed)
    candidates = rng.uniform(v.min(axis=0), v.max(axis=0), size=(6 * count, 3))
    inside = candidates[winding_numbers(v, f, candidates) > 0.5][:count]
    assert len(inside) >= count // 4
    return inside


# ----------------------------------------------------------------------------- cages
@pytest.fixture(scope="module")
def stars() -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(vertices, faces, inside points) of random star-shaped, non-convex cages."""
    out = []
    for seed, (n, spread) in enumerate([(12, 0.2), (40, 0.6), (82, 1.0)]):
        rng = np.random.default_rng(seed)
        v, f = star_cage(n, rng, spread)
        out.append((v, f, star_cage_points(v, f, 400, rng)))
    return out


@pytest.fixture(scope="module")
def coarse_cages() -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Coarse cages of our pipeline (a three-armed star, an L): closed, non-convex."""
    out = []
    for shape, skel, joints in (star_case(3), l_case()):
        coarse = build_coarse_cage(shape, skel, cut_sections(shape, skel, joints, SectionsConfig()))
        v, f = np.asarray(coarse.cage.vertices), np.asarray(coarse.cage.faces)
        out.append((v, f, _inside_points(v, f, 300, seed=len(out))))
    return out


@pytest.fixture(scope="module")
def hull_cage() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A generated cage (cage=hull) around a three-armed star, and the mesh vertices it encloses."""
    shape, _ = star(3, segments=24)
    result = o3dcage.generate_cage((shape.vertices, shape.faces), overrides=["cage=hull"])
    assert result.verification.ok
    return result.cage.vertices, result.cage.faces, shape.vertices


def test_star_cages_are_star_shaped_and_hold_their_points(stars):
    for v, f, p in stars:
        assert np.allclose(winding_numbers(v, f, p), 1.0, atol=1e-9)
        assert np.allclose(winding_numbers(v, f, 3.0 * v), 0.0, atol=1e-9)  # beyond every vertex: outside


def test_partition_of_unity_and_linear_precision_in_star_cages(stars):
    for v, f, p in stars:
        _assert_coordinates(v, f, p)


def test_partition_of_unity_and_linear_precision_in_generated_cages(coarse_cages, hull_cage):
    for v, f, p in [*coarse_cages, hull_cage]:
        _assert_coordinates(v, f, p)
    mvc = mvc_weights(*coarse_cages[0][:2], coarse_cages[0][2])
    assert (mvc < -1e-6).any()  # a non-convex cage: MVC are negative somewhere, still exact


@pytest.mark.slow
def test_coordinates_in_a_mat_cage():
    """The medial-axis pipeline's own cage (non-convex, 160 faces) around the mesh vertices."""
    shape, _ = star(3, segments=24)
    result = o3dcage.generate_cage((shape.vertices, shape.faces), overrides=["cage=mat"])
    assert result.verification.ok
    _assert_coordinates(result.cage.vertices, result.cage.faces, shape.vertices)


def test_near_the_surface_inside_and_outside(stars):
    v, f, _ = stars[1]
    rng = np.random.default_rng(7)
    for depth in ((0.999, 0.9999999), (1.0000001, 1.001)):
        p = star_cage_points(v, f, 300, rng, depth)
        w = mvc_weights(v, f, p)
        assert np.isfinite(w).all()
        assert np.abs(w.sum(axis=1) - 1.0).max() < TOL and np.abs(w @ v - p).max() < TOL


def test_mvc_outside_a_cage_keep_linear_precision(stars):
    """MVC are defined outside too (the signed mean vectors still sum to zero)."""
    v, f, _ = stars[0]
    d = np.random.default_rng(3).normal(size=(200, 3))
    p = d / np.linalg.norm(d, axis=1)[:, None] * np.random.default_rng(4).uniform(1.5, 4.0, size=(200, 1))
    w = mvc_weights(v, f, p)
    assert np.abs(w.sum(axis=1) - 1.0).max() < TOL and np.abs(w @ v - p).max() < TOL


# ----------------------------------------------------------------------------- deformations
def test_an_affine_map_of_the_cage_moves_the_points_by_that_map(stars, coarse_cages):
    rng = np.random.default_rng(11)
    for v, f, p in [stars[1], coarse_cages[0]]:
        a, t = rng.normal(size=(3, 3)) + 2.0 * np.eye(3), rng.normal(size=3)
        binding = bind(v, f, p, "mvc")
        assert np.abs(binding.deform(v @ a.T + t) - (p @ a.T + t)).max() < TOL


def test_green_coordinates_reproduce_rotations_and_uniform_scales(stars, coarse_cages):
    rng = np.random.default_rng(12)
    for v, f, p in [stars[2], coarse_cages[1]]:
        binding = bind(v, f, p, "green")
        assert np.abs(binding.deform(v) - p).max() < TOL  # the rest pose
        r, t = _random_rotation(rng), rng.normal(size=3)
        assert np.abs(binding.deform(v @ r.T + t) - (p @ r.T + t)).max() < TOL
        for scale in (0.3, 2.5):
            assert np.abs(binding.deform(scale * v + t) - (scale * p + t)).max() < TOL
        moved = binding.deform(2.0 * v @ r.T)
        assert np.abs(moved - 2.0 * p @ r.T).max() < TOL


def test_many_poses_at_once_are_the_poses_one_by_one(stars):
    """deform_many((p, c, 3)) is deform of each pose, for both methods; affine poses land exactly (mvc)."""
    rng = np.random.default_rng(13)
    v, f, p = stars[1]
    maps = [(rng.normal(size=(3, 3)) + 2.0 * np.eye(3), rng.normal(size=3)) for _ in range(3)]
    poses = np.stack([v @ a.T + t for a, t in maps] + [v + 0.05 * rng.normal(size=v.shape)])
    for method in ("mvc", "green"):
        binding = bind(v, f, p, method)
        many = binding.deform_many(poses)
        assert many.shape == (4, len(p), 3)
        for pose, moved in zip(poses, many):
            assert np.abs(moved - binding.deform(pose)).max() < TOL
    mvc = bind(v, f, p, "mvc")
    for (a, t), moved in zip(maps, mvc.deform_many(poses[:3])):
        assert np.abs(moved - (p @ a.T + t)).max() < TOL
    assert mvc.deform_many(np.zeros((0, len(v), 3))).shape == (0, len(p), 3)
    with pytest.raises(InvalidMeshError, match="not \\(p, "):
        mvc.deform_many(v)


def test_green_coordinates_of_a_stretch_are_not_affine(stars):
    """A non-uniform stretch is not reproduced (Green coordinates are conformal, not affine):
    the test above could not pass by accident of a linear map."""
    v, f, p = stars[1]
    stretch = np.diag([2.0, 1.0, 1.0])
    moved = bind(v, f, p, "green").deform(v @ stretch)
    assert np.abs(moved - p @ stretch).max() > 1e-3


# ----------------------------------------------------------------------------- degenerate positions
def test_points_on_faces_get_the_barycentric_weights(stars):
    v, f, _ = stars[1]
    rng = np.random.default_rng(5)
    face = rng.integers(0, len(f), 200)
    bary = rng.dirichlet([1.0, 1.0, 1.0], size=200)
    p = np.einsum("ki,kij->kj", bary, v[f[face]])
    expected = np.zeros((200, len(v)))
    np.add.at(expected, (np.repeat(np.arange(200), 3), f[face].ravel()), bary.ravel())
    assert np.abs(mvc_weights(v, f, p) - expected).max() < TOL


def test_points_on_edges_and_at_vertices(stars):
    v, f, _ = stars[2]
    rng = np.random.default_rng(6)
    edge = f[rng.integers(0, len(f), 100)][:, :2]
    s = rng.uniform(0.0, 1.0, size=100)
    p = (1.0 - s)[:, None] * v[edge[:, 0]] + s[:, None] * v[edge[:, 1]]
    w = mvc_weights(v, f, p)
    expected = np.zeros_like(w)
    np.add.at(expected, (np.arange(100), edge[:, 0]), 1.0 - s)
    np.add.at(expected, (np.arange(100), edge[:, 1]), s)
    assert np.isfinite(w).all() and np.abs(w - expected).max() < TOL
    assert np.array_equal(mvc_weights(v, f, v), np.eye(len(v)))


def test_green_coordinates_on_the_surface_are_refused(stars):
    v, f, p = stars[0]
    on_face = v[f[:3]].mean(axis=1)
    with pytest.raises(InvalidMeshError, match=r"3 of \d+ points are not inside the cage"):
        bind(v, f, np.vstack([p, on_face]), "green")


# ----------------------------------------------------------------------------- bindings on disk
def test_binding_round_trip(stars, tmp_path):
    v, f, p = stars[1]
    moved = v + 0.05 * np.random.default_rng(8).normal(size=v.shape)
    for method in ("mvc", "green"):
        binding = bind(v, f, p, method)
        path = binding.save(tmp_path / method)  # a folder that does not exist yet is a file name
        (tmp_path / f"dir_{method}").mkdir()
        assert binding.save(tmp_path / f"dir_{method}").name == "binding.npz"
        again = load(path, v, f)
        assert again.method == method and again.cage_hash == cage_hash(v, f)
        assert np.array_equal(again.weights, binding.weights)
        assert np.array_equal(again.deform(moved), binding.deform(moved))
        assert np.array_equal(load(tmp_path / f"dir_{method}", v, f).deform(moved), binding.deform(moved))


def test_binding_refused_for_another_cage(stars, tmp_path):
    v, f, p = stars[1]
    path = bind(v, f, p, "mvc").save(tmp_path / "binding.npz")
    other = v.copy()
    other[0] *= 1.0 + 1e-12
    with pytest.raises(ConfigError, match=r"was bound to the cage [0-9a-f]{64}, not to this cage [0-9a-f]{64}"):
        load(path, other, f)
    with pytest.raises(ConfigError, match="was bound to the cage"):
        load(path, *stars[0][:2])
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ConfigError, match="cannot read the binding"):
        load(tmp_path / "junk.npz", v, f)
    np.savez(tmp_path / "other.npz", weights=np.zeros((2, 2)))
    with pytest.raises(ConfigError, match="lacks method, cage_hash"):
        load(tmp_path / "other.npz", v, f)


# ----------------------------------------------------------------------------- bad inputs
def test_bad_cages_are_refused():
    v, f = box_arrays()
    p = np.zeros((1, 3))
    with pytest.raises(InvalidMeshError, match="not closed: 3 boundary edges"):
        mvc_weights(v, f[1:], p)
    with pytest.raises(InvalidMeshError, match="oriented outward"):
        mvc_weights(v, f[:, ::-1], p)
    flipped = f.copy()
    flipped[0] = flipped[0, ::-1]
    with pytest.raises(InvalidMeshError, match="not consistently oriented"):
        green_weights(v, flipped, p)
    with pytest.raises(InvalidMeshError, match=r"cage faces have shape \(12, 4\)"):
        bind(v, np.hstack([f, f[:, :1]]), p)
    with pytest.raises(InvalidMeshError, match=r"span \[0, 8\] but the cage has 8 vertices"):
        bind(v, np.where(f == 7, 8, f), p)
    with pytest.raises(InvalidMeshError, match="rows are not finite"):
        bind(np.where(v == v[0], np.nan, v), f, p)
    squashed = v.copy()
    squashed[:, 2] = 0.0
    with pytest.raises(InvalidMeshError, match="zero area"):
        bind(squashed, f, p)


def test_bad_points_and_methods_are_refused(stars):
    v, f, p = stars[0]
    with pytest.raises(InvalidMeshError, match=r"points have shape \(5, 2\), expected \(n, 3\)"):
        mvc_weights(v, f, np.zeros((5, 2)))
    with pytest.raises(InvalidMeshError, match="1 of 2 rows are not finite"):
        bind(v, f, [[0.0, 0.0, 0.0], [np.inf, 0.0, 0.0]])
    with pytest.raises(ConfigError, match="unknown binding method 'harmonic'; choose from mvc, green"):
        bind(v, f, p, "harmonic")
    with pytest.raises(InvalidMeshError, match="not inside the cage"):
        bind(v, f, 5.0 * p[:4] + 10.0, "green")
    binding = bind(v, f, p)
    with pytest.raises(InvalidMeshError, match=f"deformed cage has 3 vertices, the binding's cage {len(v)}"):
        binding.deform(v[:3])
    assert bind(v, f, np.zeros((0, 3))).deform(v).shape == (0, 3)
    with pytest.raises(InvalidMeshError, match=r"coordinates of shape \(2, 3\) / None do not fit a cage"):
        Binding("mvc", np.zeros((2, 3)), v, f, cage_hash(v, f))
