"""detector.blazeface on the sample portrait and on awkward frames."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from facegraph.values.face import Faces
from facegraph.engine.testing import run_graph, source, stamped
from tests.support.face import model_ready, portrait, two_faces

pytestmark = pytest.mark.usefixtures("model")


@pytest.fixture(scope="module")
def model():
    return model_ready()


def detect(frames, **config):
    run = run_graph([source("src", stamped(frames), "Frame"),
                     {"id": "det", "type": "detector.blazeface", "inputs": {"frame": "src.out"}, "config": config}],
                    "det.faces")
    values = run.values
    assert run.exit_code == 0
    return values, run


def test_finds_the_portrait_face_with_keypoints_in_order():
    (faces,), _ = detect([portrait()])
    assert isinstance(faces, Faces) and faces.image_size == (512, 512) and len(faces.faces) == 1
    face = faces.faces[0]
    assert face.score > 0.9 and face.track_id == 0
    x0, y0, x1, y1 = face.box.tolist()
    assert 150 < x0 < 200 and 230 < x1 < 290 and 40 < y0 < 100 and 140 < y1 < 200
    eye_a, eye_b, nose, mouth = face.keypoints[:4]
    assert eye_a[0] < nose[0] < eye_b[0]          # eyes either side of the nose
    assert eye_a[1] < nose[1] < mouth[1]           # eyes above nose above mouth
    assert x0 < nose[0] < x1 and y0 < nose[1] < y1


def test_gray_bgra_tiny_and_huge_frames():
    image = portrait()
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    bgra = cv2.cvtColor(image, cv2.COLOR_BGR2BGRA)
    huge = cv2.resize(image, (3072, 3072), interpolation=cv2.INTER_LINEAR)
    tiny = np.full((3, 2, 3), 128, np.uint8)
    values, result = detect([image, gray, bgra, huge, tiny])
    base = values[0].faces[0].box
    np.testing.assert_allclose(values[1].faces[0].box, base, atol=6)   # gray changes the scores a little
    np.testing.assert_allclose(values[2].faces[0].box, base, atol=0.5)
    np.testing.assert_allclose(values[3].faces[0].box / 6, base, atol=2)
    assert values[4].faces == () and values[4].image_size == (2, 3)
    assert result.stats.nodes["det"].errors == 0


def test_no_face_is_an_empty_list_and_a_bad_packet_is_a_counted_error():
    blank = np.full((240, 320, 3), 90, np.uint8)
    values, result = detect([blank, np.zeros((8, 8), np.float32), portrait()])
    assert [len(v.faces) for v in values] == [0, 1]
    assert result.stats.nodes["det"].errors == 1


def test_max_faces_and_stable_track_ids():
    frames = [two_faces(s) for s in (0, 8, 16, -10)]
    values, _ = detect(frames, max_faces=2)
    assert all(len(v.faces) == 2 for v in values)
    by_side = [{("left" if f.box[0] < 280 else "right"): f.track_id for f in v.faces} for v in values]
    assert by_side[0]["left"] != by_side[0]["right"]
    assert all(ids == by_side[0] for ids in by_side)
    (one,), _ = detect([two_faces()], max_faces=1)
    assert len(one.faces) == 1


def test_min_score_filters():
    (faces,), _ = detect([portrait()], min_score=0.9999)
    assert faces.faces == ()
