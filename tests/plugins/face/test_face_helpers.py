"""Pure helpers of the face pipeline: anchors, decoding, NMS, crops, ROIs, geometry reader, pose, track ids."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

from facegraph.plugins.face.mediapipe import anchors, crops, nms
from facegraph.plugins.face.mediapipe import canonical_face as geometry, geometry_pipeline as pose
from facegraph.plugins.face.track_ids import TrackIds


def test_anchor_grid_matches_mediapipe_layout():
    a = anchors.short_range_anchors()
    assert a.shape == (896, 2)
    # 16x16 grid with 2 anchors per cell first (stride 8), then 8x8 with 6 (three stride-16 layers)
    np.testing.assert_allclose(a[0], [0.5 / 16, 0.5 / 16])
    np.testing.assert_allclose(a[1], a[0])
    np.testing.assert_allclose(a[2], [1.5 / 16, 0.5 / 16])
    np.testing.assert_allclose(a[512], [0.5 / 8, 0.5 / 8])
    np.testing.assert_allclose(a[517], a[512])
    np.testing.assert_allclose(a[518], [1.5 / 8, 0.5 / 8])
    np.testing.assert_allclose(a[-1], [7.5 / 8, 7.5 / 8])


def test_decode_applies_anchor_offsets_scale_and_threshold():
    raw = np.zeros((1, 896, 16), np.float32)
    logits = np.full((1, 896, 1), -10.0, np.float32)
    raw[0, 2, :4] = [12.8, -6.4, 32.0, 16.0]          # dx, dy, w, h in tensor pixels
    raw[0, 2, 4:6] = [1.28, 2.56]                      # keypoint 0 offset
    logits[0, 2, 0] = 1e6                              # clipped to 100: no overflow, score 1
    scores, boxes, kps = anchors.decode(raw, logits, 0.5)
    assert scores.shape == (1,) and scores[0] == pytest.approx(1.0)
    cx, cy = 1.5 / 16 + 0.1, 0.5 / 16 - 0.05
    np.testing.assert_allclose(boxes[0], [cx - 0.125, cy - 0.0625, cx + 0.125, cy + 0.0625])
    np.testing.assert_allclose(kps[0, 0], [1.5 / 16 + 0.01, 0.5 / 16 + 0.02])


def test_weighted_nms_averages_a_cluster_and_keeps_the_top_score():
    boxes = np.array([[0, 0, 1, 1], [0.1, 0, 1.1, 1], [5, 5, 6, 6]], float)
    scores = np.array([0.9, 0.6, 0.8])
    kps = np.zeros((3, 6, 2))
    kps[1] += 1.0
    out = nms.weighted_nms(scores, boxes, kps, 0.5)
    assert [round(s, 2) for s, _, _ in out] == [0.9, 0.8]
    np.testing.assert_allclose(out[0][1], [0.04, 0, 1.04, 1])  # 0.6 / 1.5 of the way to box 1
    np.testing.assert_allclose(out[0][2], 0.4)
    np.testing.assert_allclose(out[1][1], boxes[2])


def test_crop_of_an_axis_aligned_roi_is_a_plain_resize_in_rgb():
    frame = np.zeros((100, 200, 3), np.uint8)
    frame[:, :100] = (255, 0, 0)      # left half blue in BGR
    tensor, _ = crops.image_to_tensor(frame, (100, 50, 200, 100, 0.0), 64, (0.0, 1.0),
                                      letterbox=False, border_zero=False)
    assert tensor.shape == (1, 64, 64, 3) and tensor.dtype == np.float32
    assert tensor[0, 32, 5].tolist() == [0.0, 0.0, 1.0]   # RGB: blue is the last channel
    assert tensor[0, 32, 60].tolist() == [0.0, 0.0, 0.0]


def test_letterbox_pads_with_the_low_end_of_the_range():
    frame = np.full((50, 100, 3), 255, np.uint8)
    tensor, roi = crops.image_to_tensor(frame, (50, 25, 100, 50, 0.0), 128, (-1.0, 1.0),
                                        letterbox=True, border_zero=True)
    assert roi[2:4] == (100, 100)
    assert tensor[0, 5, 64, 0] == -1.0 and tensor[0, 64, 64, 0] == 1.0


def test_fixed_point_crop_samples_at_1_32_px_as_mediapipes_opencv():
    # a 3 px ramp 0, 96, 192 upscaled 3x: output pixel 1 samples source x = 1/3, which the
    # old fixed-point warp rounds to 11/32 (96 * 11/32 = 33) and exact bilinear leaves at 32
    frame = np.repeat(np.array([[0, 96, 192]], np.uint8), 3, axis=0)[:, :, None].repeat(3, axis=2)
    tensor, _ = crops.image_to_tensor(frame, (1.5, 1.5, 3, 3, 0.0), 9, (0.0, 255.0),
                                      letterbox=False, border_zero=False, fixed_point=True)
    assert tensor[0, 0, :4, 0].tolist() == [0.0, 33.0, 63.0, 96.0]
    matrix = np.diag([3.0, 3.0, 1.0])
    np.testing.assert_array_equal(crops.fixed_point_warp(frame, matrix, 9, 1)[0, :4, 0], [0, 33, 63, 96])


@pytest.mark.parametrize("shape", [(40, 60), (40, 60, 1), (40, 60, 4)])
def test_gray_and_bgra_frames_crop_like_bgr(shape):
    bgr = np.random.default_rng(0).integers(0, 255, (40, 60, 3), dtype=np.uint8)
    if len(shape) == 2 or shape[2] == 1:
        bgr[:] = bgr[:, :, :1]
        frame = bgr[:, :, 0].reshape(shape)
    else:
        frame = np.dstack([bgr, np.full((40, 60), 7, np.uint8)])
    frame = crops.check_frame(frame)
    roi = (30, 20, 30, 30, 0.3)
    a, _ = crops.image_to_tensor(frame, roi, 16, (0, 1), False, False)
    b, _ = crops.image_to_tensor(bgr, roi, 16, (0, 1), False, False)
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("bad", [np.zeros((4, 4), np.float32), np.zeros((0, 5, 3), np.uint8),
                                 np.zeros((4, 4, 2), np.uint8), "frame"])
def test_bad_frames_are_value_errors(bad):
    with pytest.raises(ValueError):
        crops.check_frame(bad)


def test_detection_roi_rotation_follows_the_eyes():
    box = np.array([0.4, 0.4, 0.6, 0.6])
    level = np.array([[0.45, 0.45], [0.55, 0.45], [0, 0], [0, 0], [0, 0], [0, 0]])
    roi = crops.detection_roi(box, level, 100, 100)
    assert roi.rotation == pytest.approx(0.0)
    assert (roi.width, roi.height) == pytest.approx((0.3, 0.3))
    tilted = level.copy()
    tilted[1] = [0.55, 0.55]     # right eye lower: the face is rotated clockwise by 45 degrees
    assert crops.detection_roi(box, tilted, 100, 100).rotation == pytest.approx(math.pi / 4)


def test_landmarks_roi_is_square_in_pixels_and_projection_maps_the_crop_corners():
    rng = np.random.default_rng(1)
    points = rng.uniform(0.3, 0.6, (478, 3))
    roi = crops.landmarks_roi(points, 640, 480)
    assert roi.width * 640 == pytest.approx(roi.height * 480)
    rotated = crops.NormRect(0.5, 0.5, 0.25, 0.25 * 640 / 480, math.pi / 2)   # 160 px square, turned 90 deg
    corners = crops.project_from_roi(np.array([[0.5, 0.5, 0.1], [0.0, 0.0, 0.0]]), rotated, 640, 480)
    # centre stays; z scales by the crop's x axis in frame units: turned 90 degrees it spans 160 of 480 px
    np.testing.assert_allclose(corners[0], [0.5, 0.5, 0.1 * 160 / 480], atol=1e-12)
    # the crop's top-left corner lands top-right in the frame: (320 + 80, 240 - 80) px
    np.testing.assert_allclose(corners[1, :2], [400 / 640, 160 / 480], atol=1e-12)


def _field(number, wire, payload):
    key = bytes([number << 3 | wire])
    if wire == 2:
        return key + bytes([len(payload)]) + payload
    return key + payload


def test_geometry_reader_accepts_packed_and_unpacked_fields():
    vertices = [0.0, 1.0, 2.0, 0.5, 0.5, 3.0, 4.0, 5.0, 0.1, 0.2, 6.0, 7.0, 8.0, 0.3, 0.4]
    unpacked = b"".join(_field(3, 5, struct.pack("<f", v)) for v in vertices[:10])
    packed = _field(3, 2, struct.pack("<5f", *vertices[10:]))
    indices = _field(4, 2, bytes([0, 1, 2]))
    mesh = _field(1, 0, b"\x00") + _field(2, 0, b"\x00") + unpacked + packed + indices
    ref = _field(1, 0, b"\x02") + _field(2, 5, struct.pack("<f", 0.25))
    blob = _field(3, 0, b"\x01") + _field(1, 2, mesh) + _field(2, 2, ref)
    face = geometry.parse_canonical_face(blob)
    np.testing.assert_allclose(face.vertices, [[0, 1, 2], [3, 4, 5], [6, 7, 8]])
    np.testing.assert_allclose(face.uv[0], [0.5, 0.5])
    assert face.triangles.tolist() == [[0, 1, 2]]
    np.testing.assert_allclose(face.weights, [0, 0, 0.25])


@pytest.mark.requires_model
def test_canonical_face_from_the_bundle():
    from facegraph.plugins.face.mediapipe import bundle
    face = geometry.parse_canonical_face(bundle.member("", bundle.GEOMETRY))
    assert face.vertices.shape == (468, 3) and face.triangles.shape == (898, 3)
    assert np.count_nonzero(face.weights) == 33
    np.testing.assert_allclose(face.vertices[1], [0, -1.13, 7.48], atol=0.01)   # nose tip


def test_weighted_procrustes_recovers_a_similarity_transform():
    rng = np.random.default_rng(2)
    src = rng.normal(size=(3, 40))
    angle = 0.4
    r = np.array([[math.cos(angle), 0, math.sin(angle)], [0, 1, 0], [-math.sin(angle), 0, math.cos(angle)]])
    dst = 2.5 * r @ src + np.array([[1.0], [-2.0], [30.0]])
    m = pose.weighted_procrustes(src, dst, rng.uniform(0.1, 1.0, 40))
    np.testing.assert_allclose(m[:3, :3], 2.5 * r, atol=1e-9)
    np.testing.assert_allclose(m[:3, 3], [1, -2, 30], atol=1e-9)
    yaw, pitch, roll = pose.euler_degrees(m[:3, :3])
    assert (yaw, pitch, roll) == pytest.approx((math.degrees(angle), 0, 0), abs=1e-6)


def test_track_ids_follow_boxes_and_are_never_reused():
    ids = TrackIds(0.3)
    a, b = [0, 0, 10, 10], [20, 0, 30, 10]
    assert ids.assign(np.array([a, b])) == [0, 1]
    assert ids.assign(np.array([[21, 0, 31, 10], [1, 0, 11, 10]])) == [1, 0]   # order swapped
    assert ids.assign(np.array([[1, 0, 11, 10]])) == [0]                       # one left
    assert ids.assign(np.array([[1, 0, 11, 10], [21, 0, 31, 10]])) == [0, 2]   # back, new id
    assert ids.assign(np.zeros((0, 4))) == []


def test_one_euro_passes_the_first_value_and_follows_a_step_partially():
    from facegraph.plugins.face.mediapipe.landmark_smoothing import OneEuro

    f = OneEuro()
    np.testing.assert_array_equal(f(0.0, np.array([1.0, 2.0])), [1.0, 2.0])
    np.testing.assert_array_equal(f(0.0, np.array([5.0, 5.0])), [5.0, 5.0])   # same time: unfiltered
    still = f(1 / 30, np.array([1.0, 2.0]))
    np.testing.assert_allclose(still, [1.0, 2.0])
    moved = f(2 / 30, np.array([1.0, 3.0]), value_scale=0.01)
    assert still[1] < moved[1] < 3.0 and moved[0] == pytest.approx(1.0)
    f.reset()
    np.testing.assert_array_equal(f(3 / 30, np.array([7.0, 7.0])), [7.0, 7.0])
