"""raster.py (numba) against the numpy path of render.py: the same pixels, bit for bit.

The references below are written here from render.visible_fragments and the numpy np.add.at
normals (the code Renderer.render_vertices used before raster.py), so they stay a reference
when Renderer calls raster.py itself.
"""

import numpy as np
import pytest

from facegraph.plugins.rigs import raster
from facegraph.plugins.rigs.render import Renderer, rasterize, visible_fragments
from facegraph.plugins.rigs.rig import load_rig
from tests.support import FACS50

GREY = np.array([127, 127, 127], np.uint8)


def numpy_shade(points, triangles, vertex_bgr, background, size):
    """The Gouraud tail of Renderer.render_vertices on visible_fragments (the numpy reference)."""
    pix, tri, l1, l2 = visible_fragments(points, triangles, size)
    corners = triangles[tri]
    c0 = vertex_bgr[corners[:, 0]]
    rgb = c0 + (vertex_bgr[corners[:, 1]] - c0) * l1[:, None] + (vertex_bgr[corners[:, 2]] - c0) * l2[:, None]
    image = np.empty((size * size, 3), np.uint8)
    image[:] = background
    image[pix] = np.clip(rgb + 0.5, 0, 255).astype(np.uint8)
    return image.reshape(size, size, 3)


def numpy_normals(vertices, triangles):
    v0, v1, v2 = vertices[triangles[:, 0]], vertices[triangles[:, 1]], vertices[triangles[:, 2]]
    face_n = np.cross(v1 - v0, v2 - v0)
    normals = np.zeros_like(vertices)
    np.add.at(normals, triangles.reshape(-1), np.repeat(face_n, 3, axis=0))
    return normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)


def assert_same(points, triangles, vertex_bgr, size, background=GREY):
    expected = numpy_shade(points, triangles, vertex_bgr, background, size)
    image = raster.shade(points, triangles, vertex_bgr, background, size)
    differ = (image != expected).any(axis=2)
    assert not differ.any(), f"{differ.sum()} pixels differ, first at {np.argwhere(differ)[:5].tolist()}"
    tri, bary = raster.rasterize(points, triangles, size)
    tri0, bary0 = rasterize(points, triangles, size)
    np.testing.assert_array_equal(tri, tri0)
    np.testing.assert_array_equal(bary, bary0)
    return image


@pytest.fixture(scope="module")
def facs50():
    rig = load_rig(FACS50)
    return rig, Renderer.for_rig(rig, 256)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_facs50_renders_are_pixel_identical_to_numpy(facs50, seed):
    rig, renderer = facs50
    geo = rig.geometry()
    rng = np.random.default_rng(seed)
    weights = (rng.uniform(0, 1, len(rig.names)) * (rng.random(len(rig.names)) < 0.3)).astype(np.float32)
    vertices = geo.deformed(weights)
    normals = raster.vertex_normals(vertices, geo.triangles)
    np.testing.assert_array_equal(normals, numpy_normals(vertices, geo.triangles))
    light = renderer.light
    shade = np.clip(normals @ light, 0, 1) * (1 - renderer.ambient) + renderer.ambient
    vertex_bgr = (geo.colors * shade[:, None])[:, ::-1] * 255
    image = assert_same(renderer.camera.project(vertices), geo.triangles, vertex_bgr, 256, renderer.background)
    assert (image != renderer.background).any(axis=2).mean() > 0.3   # the face is there


def test_facs50_at_other_sizes(facs50):
    rig, _ = facs50
    geo = rig.geometry()
    for size in (17, 64, 300):
        renderer = Renderer(geo, size)
        colors = (geo.colors * 255).astype(np.float32)
        assert_same(renderer.camera.project(geo.neutral), geo.triangles, colors, size)


def test_nearer_triangle_wins_in_either_order_and_exact_ties_go_to_the_highest_id():
    # Counter-clockwise on screen as seen from +z is clockwise in image coordinates (y down): front.
    base = np.array([[4, 4, 0], [4, 28, 0], [28, 4, 0]], np.float32)
    points = np.concatenate([base + (0, 0, 1), base + (0, 0, 3), base + (0, 0, 3)])   # far, near, near tie
    bgr = np.repeat(np.array([[255, 0, 0], [0, 255, 0], [0, 0, 255]], np.float32), 3, axis=0)
    for order in ([0, 1, 2], [2, 1, 0], [1, 0, 2]):
        tris = np.array([[3 * k, 3 * k + 1, 3 * k + 2] for k in order], np.int32)
        image = assert_same(points, tris, bgr, 32)
        highest_near = max((i for i, k in enumerate(order) if k > 0))    # the near tie with the higher id
        assert image[8, 8].tolist() == bgr[3 * order[highest_near]].astype(np.uint8).tolist()
        assert image[30, 30].tolist() == GREY.tolist()


def test_back_faces_degenerate_and_off_screen_triangles():
    size = 40
    points = np.array([
        [5, 5, 10], [5, 30, 10], [30, 5, 10],                # front face
        [5, 5, 19], [30, 5, 19], [5, 30, 19],                # its back face, nearer: culled, so invisible
        [10, 10, 20], [20, 20, 20], [30, 30, 20],            # collinear: zero area
        [12, 12, 20], [12, 12, 20], [25, 3, 20],             # repeated vertex
        [-40, -40, 5], [-40, 200, 5], [200, -40, 5],         # larger than the image on every side
        [100, 100, 1], [100, 140, 1], [140, 100, 1],         # wholly off-screen
        [20.2, 20.2, 30], [20.2, 20.4, 30], [20.4, 20.2, 30],   # between pixel centres: covers none
        [-5, 10, 40], [-5, 20, 40], [3, 10, 40],             # partly left of the image
        [36, 36, 40], [36, 60, 40], [60, 36, 40],            # partly below/right of the image
    ], np.float32)
    tris = np.arange(len(points), dtype=np.int32).reshape(-1, 3)
    bgr = np.random.default_rng(0).uniform(0, 255, (len(points), 3)).astype(np.float32)
    image = assert_same(points, tris, bgr, size)
    tri, _ = raster.rasterize(points, tris, size)
    assert set(np.unique(tri)) == {0, 4, 7, 8}    # never the back face, the degenerate or off-screen ones
    assert (tri != -1).all()                        # the big triangle covers everything
    assert image.shape == (size, size, 3) and image.dtype == np.uint8


def test_edges_through_pixel_centres_and_exact_ties_in_random_meshes():
    """Vertices on a half-pixel grid and integer depths make shared edges, boundary pixels and ties common."""
    rng = np.random.default_rng(3)
    for size in (24, 50):
        points = np.concatenate([rng.integers(-6, 2 * size + 6, (300, 2)) / 2, rng.integers(0, 4, (300, 1))], 1)
        points = points.astype(np.float32)
        tris = rng.integers(0, len(points), (400, 3)).astype(np.int32)
        bgr = rng.uniform(-20, 280, (len(points), 3)).astype(np.float32)    # clipping both ends too
        image = assert_same(points, tris, bgr, size)
        assert (image != GREY).any(axis=2).mean() > 0.5


def test_random_float_meshes_with_perspective_free_depths():
    rng = np.random.default_rng(4)
    size = 64
    centres = rng.uniform(-10, size + 10, (150, 1, 3)).astype(np.float32)
    points = (centres + rng.normal(0, 8, (150, 3, 3))).reshape(-1, 3).astype(np.float32)
    tris = np.arange(len(points), dtype=np.int32).reshape(-1, 3)
    bgr = rng.uniform(0, 255, (len(points), 3)).astype(np.float32)
    assert_same(points, tris, bgr, size)


def test_nan_vertex_and_empty_mesh_give_background():
    points = np.array([[5, 5, 0], [5, 30, 0], [np.nan, 5, 0]], np.float32)
    tris = np.array([[0, 1, 2]], np.int32)
    with np.errstate(invalid="ignore"):
        assert_same(points, tris, np.zeros((3, 3), np.float32), 32)
    assert (raster.shade(points, tris, np.zeros((3, 3)), GREY, 32) == GREY).all()
    empty = raster.shade(points, np.zeros((0, 3), np.int32), np.zeros((3, 3)), GREY, 8)
    assert (empty == GREY).all()


def test_inputs_are_converted_and_bad_ones_refused():
    points = np.array([[4, 4, 0], [4, 28, 0], [28, 4, 0]], np.float64)
    tris = np.array([[0, 1, 2]], np.int64)
    bgr = np.full((3, 3), 200.0)
    image = raster.shade(points, tris, bgr, (1, 2, 3), 32)
    assert image[8, 8].tolist() == [200, 200, 200] and image[31, 31].tolist() == [1, 2, 3]
    with pytest.raises(ValueError, match="indices"):
        raster.shade(points, np.array([[0, 1, 3]]), bgr, GREY, 32)
    with pytest.raises(ValueError, match="vertex_bgr"):
        raster.shade(points, tris, bgr[:2], GREY, 32)
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        raster.vertex_normals(points[:, :2], tris)


def test_vertex_normals_match_numpy_on_a_random_mesh_with_unused_and_degenerate_vertices():
    rng = np.random.default_rng(5)
    vertices = rng.normal(0, 1, (500, 3)).astype(np.float32)
    tris = rng.integers(0, 400, (900, 3)).astype(np.int32)    # vertices 400.. are unused: zero normal
    tris[:10, 1] = tris[:10, 0]                               # degenerate faces add nothing
    normals = raster.vertex_normals(vertices, tris)
    np.testing.assert_array_equal(normals, numpy_normals(vertices, tris))
    assert (normals[400:] == 0).all()
    np.testing.assert_allclose(np.linalg.norm(normals[np.unique(tris)], axis=1), 1, atol=1e-5)
