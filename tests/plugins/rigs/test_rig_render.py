"""Renderer and the facs50 sample rig: determinism, z-buffer, each shape moves its region, `rig render`."""

import json

import cv2
import numpy as np
import pytest

from facegraph.plugins.rigs.render import Renderer, rasterize
from facegraph.plugins.rigs.rig import load_rig
from tests.support import FACS50
from tests.support.rigs import write_gltf_rig

UPPER = {"brow", "eye", "gaze", "nose"}
LOWER = {"mouth", "jaw", "chin"}


@pytest.fixture(scope="module")
def facs50():
    rig = load_rig(FACS50)
    return rig, Renderer.for_rig(rig, 256)


def test_sample_rig_has_46_action_units_then_4_gaze(facs50):
    rig, _ = facs50
    assert len(rig.shapes) == 50
    assert all(s.au is not None for s in rig.shapes[:46]) and len({s.name for s in rig.shapes}) == 50
    assert [s.region for s in rig.shapes[46:]] == ["gaze"] * 4
    assert rig.landmarks is not None and len(rig.landmarks.vertices) == 478
    assert rig.geometry().deltas.shape[0] == 50


def test_same_weights_give_identical_pixels(facs50):
    rig, renderer = facs50
    w = np.random.default_rng(1).uniform(0, 1, len(rig.names)).astype(np.float32)
    first = renderer.render(w)
    assert first.shape == (256, 256, 3) and first.dtype == np.uint8
    np.testing.assert_array_equal(first, renderer.render(w))
    np.testing.assert_array_equal(first, Renderer.for_rig(rig, 256).render(w))


def test_neutral_shows_dark_pupils_on_light_sclera_and_a_closed_mouth(facs50):
    rig, renderer = facs50
    geo = rig.geometry()
    image = renderer.render(np.zeros(len(rig.names)))
    points = renderer.camera.project(geo.neutral)
    for vertex in rig.landmarks.vertices[468], rig.landmarks.vertices[473]:   # iris centres
        x, y = points[vertex, :2].astype(int)
        assert image[y, x].max() < 40   # pupil
    jaw = rig.names.index("AU26")
    opened = renderer.render(np.eye(len(rig.names))[jaw])
    x, y = ((points[13, :2] + points[14, :2]) / 2).astype(int)   # between the inner lips
    assert image[y, x].mean() > 80 or image[y + 1, x].mean() > 80    # lips meet at rest
    dark = (opened.max(axis=2) < 50).sum() - (image.max(axis=2) < 50).sum()
    assert dark > 300    # the jaw drop shows the dark mouth cavity


def test_each_shape_visibly_moves_its_own_region(facs50):
    rig, renderer = facs50
    geo = rig.geometry()
    neutral = renderer.render(np.zeros(len(rig.names))).astype(int)
    nose_y = renderer.camera.project(geo.neutral)[1, 1]
    for i, shape in enumerate(rig.shapes):
        changed = np.abs(renderer.render(np.eye(len(rig.names))[i]).astype(int) - neutral).max(axis=2) > 12
        ys, xs = np.nonzero(changed)
        assert len(ys) >= 40, f"{shape.name} changes only {len(ys)} pixels"
        moving = np.linalg.norm(geo.deltas[i], axis=1)
        where = renderer.camera.project(geo.neutral)[moving > 0.5 * moving.max(), :2].mean(axis=0)
        assert np.hypot(xs.mean() - where[0], ys.mean() - where[1]) < 40, shape.name
        if shape.region in UPPER - {"nose"}:
            assert ys.mean() < nose_y, shape.name
        if shape.region in LOWER:
            assert ys.mean() > nose_y, shape.name


def test_left_shapes_move_the_image_right_half(facs50):
    rig, renderer = facs50
    neutral = renderer.render(np.zeros(len(rig.names))).astype(int)
    for i, shape in enumerate(rig.shapes):
        if shape.side in ("L", "R"):
            changed = np.abs(renderer.render(np.eye(len(rig.names))[i]).astype(int) - neutral).max(axis=2) > 12
            xs = np.nonzero(changed)[1]
            assert (xs.mean() > 128) == (shape.side == "L"), shape.name   # subject's left is image right


def test_z_buffer_keeps_the_nearer_triangle_whatever_the_order():
    near = np.array([[10, 10, 5], [50, 10, 5], [10, 50, 5]], np.float32)
    far = near + (0, 0, -3)
    points = np.concatenate([far, near])
    for tris in (np.array([[0, 2, 1], [3, 5, 4]]), np.array([[3, 5, 4], [0, 2, 1]])):
        tri, bary = rasterize(points, tris, 64)
        inside = tri[15, 15]
        assert tris[inside][0] == 3   # the near triangle wins
        np.testing.assert_allclose(bary[15, 15].sum(), 1.0, atol=1e-5)
    assert tri[60, 60] == -1


def test_back_faces_are_culled():
    points = np.array([[10, 10, 0], [50, 10, 0], [10, 50, 0]], np.float32)
    tri, _ = rasterize(points, np.array([[0, 1, 2]]), 64)   # clockwise on screen seen from +z: a back face
    assert (tri == -1).all()


def test_quad_rig_renders_its_colours(tmp_path):
    rig = load_rig(write_gltf_rig(tmp_path))
    image = Renderer(rig.geometry(), size=64, ambient=1.0).render([0, 0])
    assert (image[32, 32] != image[0, 0]).any()
    bg = Renderer(rig.geometry(), size=64, background=(1, 0, 0)).render([0, 0])[0, 0]
    assert bg.tolist() == [0, 0, 255]   # BGR


def test_rig_render_command_writes_the_png(tmp_path, cli):
    weights = tmp_path / "w.json"
    weights.write_text(json.dumps({"AU26": 1.0, "gazeLeft": 0.5}))
    out = tmp_path / "out.png"
    code, stdout, stderr = cli("rig", "render", FACS50, "--weights", weights, "-o", out, "--size", "128")
    assert code == 0, stderr
    image = cv2.imread(str(out))
    assert image.shape == (128, 128, 3)
    rig = load_rig(FACS50)
    expected = Renderer.for_rig(rig, 128).render(rig.weights_vector({"AU26": 1.0, "gazeLeft": 0.5}))
    np.testing.assert_array_equal(image, expected)


@pytest.mark.parametrize("content, message", [
    ('{"AU266": 1}', "has no blendshape 'AU266'; did you mean 'AU26'"),
    ('{"AU26": 2}', "'AU26': expected a weight in [0, 1], found 2"),
    ('[1, 2]', "expected a JSON object"),
    ('{oops', "not valid JSON"),
])
def test_rig_render_mistakes_are_one_line(tmp_path, cli, content, message):
    weights = tmp_path / "w.json"
    weights.write_text(content)
    code, _, stderr = cli("rig", "render", FACS50, "--weights", weights, "-o", tmp_path / "o.png")
    assert code == 1 and message in stderr and "Traceback" not in stderr
    assert len(stderr.strip().splitlines()) == 1


def test_rig_render_of_a_missing_rig(tmp_path, cli):
    code, _, stderr = cli("rig", "render", tmp_path / "nope.yaml", "-o", tmp_path / "o.png")
    assert code == 1 and "nope.yaml: cannot read rig file" in stderr


def test_arkit_variant_speaks_mediapipe_names_on_the_same_face(facs50):
    from facegraph.values.arkit import NAMES

    rig, renderer = facs50
    arkit = load_rig(FACS50.with_name("arkit52.yaml"))
    assert arkit.names == tuple(n for n in NAMES if n != "_neutral")   # MediaPipe's order; no tongueOut
    geo = arkit.geometry()
    np.testing.assert_array_equal(geo.neutral, rig.geometry().neutral)
    # shapes reuse the AU shapes where FACS and ARKit agree
    np.testing.assert_array_equal(geo.deltas[arkit.names.index("mouthSmileLeft")],
                                  rig.geometry().deltas[rig.names.index("AU12_L")])
    other = Renderer.for_rig(arkit, 256)
    assert all(np.abs(other.render(np.eye(51)[i]).astype(int) - other.render(np.zeros(51)).astype(int)).max() > 12
               for i in range(51))
