"""Seats (`face: left | right | largest`): a performer stays on their avatar across frames, a crossing and a loss.

The unit tests drive `Seat` with hand-made expressions; the last test renders two faces (the facs50 rig,
one with the jaw open) that cross, one leaving and coming back, and runs the real tracker and two mappers.
"""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from facegraph.engine import build_graph
from facegraph.plugins.mappers.seats import FORGET_FRAMES, Seat
from facegraph.values.face import Expression, FaceExpression
from tests.support import FACS50

WIDTH = 800


def frame(*faces: tuple[int, float]) -> Expression:
    """One frame's expression: each face is (track id, centre x in pixels), 100 px wide; value = track id."""
    return Expression(tuple(FaceExpression(("id",), [track], None, track, {"box": (x - 50, 100, x + 50, 200)})
                            for track, x in faces), "test", (WIDTH, 480))


def ids(seat: Seat, frames) -> list:
    return [None if (face := seat.pick(f)) is None else face.track_id for f in frames]


def test_left_and_right_take_their_half_then_follow_their_performer_across():
    crossing = [frame((1, 100 + 20 * i), (2, 700 - 20 * i)) for i in range(31)]   # 1 ends right, 2 ends left
    assert ids(Seat("left"), crossing) == [1] * 31
    assert ids(Seat("right"), crossing) == [2] * 31


def test_a_seat_never_takes_the_other_performer_and_takes_back_a_new_face_near_where_its_own_left():
    right = Seat("right")
    frames = ([frame((1, 200), (2, 600))] * 5 + [frame((1, 200))] * 10          # 2 leaves at the right edge
              + [frame((1, 200), (3, 750))] * 5)                                 # someone new comes in there
    assert ids(right, frames) == [2] * 5 + [None] * 10 + [3] * 5
    left = Seat("left")
    assert ids(left, frames) == [1] * 20


def test_a_single_face_in_one_half_takes_only_that_seat():
    frames = [frame((1, 150))] * 3 + [frame((1, 150), (2, 650))] * 3
    assert ids(Seat("left"), frames) == [1] * 6
    assert ids(Seat("right"), frames) == [None] * 3 + [2] * 3


def test_largest_keeps_its_face_when_a_bystander_comes_nearer():
    def sized(track, x, half_width):
        return FaceExpression(("id",), [track], None, track, {"box": (x - half_width, 100, x + half_width, 200)})

    frames = [Expression((sized(1, 300, 80), sized(2, 600, 40 + 20 * i)), "test", (WIDTH, 480)) for i in range(5)]
    assert ids(Seat("largest"), frames) == [1] * 5          # 2 grows to 120 px half-width, 1 stays held


def test_ids_seen_beside_the_performer_are_forgotten_after_a_while():
    seat = Seat("right")
    seat.pick(frame((1, 200), (2, 600)))
    for _ in range(FORGET_FRAMES + 1):
        seat.pick(frame((2, 600)))
    assert 1 not in seat.others and seat.held == 2


def test_first_and_a_track_id_hold_nothing():
    frames = [frame((4, 600), (5, 100)), frame((5, 100))]
    assert ids(Seat("first"), frames) == [4, 5]
    assert ids(Seat(5), frames) == [5, 5] and ids(Seat(4), frames) == [4, None]


def two_performers_video(path) -> None:
    """A neutral face (top) and an open-jawed one (bottom) cross; the bottom one leaves left and comes back."""
    from facegraph.plugins.rigs.render import Renderer
    from facegraph.plugins.rigs.rig import load_rig

    rig = load_rig(FACS50)
    renderer = Renderer.for_rig(rig, 200)
    calm, open_jaw = renderer.render(rig.weights_vector({})), renderer.render(rig.weights_vector({"AU26": 1.0}))
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30, (WIDTH, 480))
    for i in range(150):
        canvas = np.full((480, WIDTH, 3), 40, np.uint8)
        t = min(i, 60) / 60
        top, bottom = int(40 + 520 * t), int(560 - 520 * t)
        if 60 <= i < 85:
            bottom = 40 - 12 * (i - 60)          # walks out at the left edge
        elif 85 <= i < 105:
            bottom = -400                        # gone
        elif i >= 105:
            bottom = -200 + 12 * min(i - 105, 20)   # and back in where they left
        for image, x, y in ((calm, top, 20), (open_jaw, bottom, 270)):
            x0, x1 = max(0, x), min(WIDTH, x + 200)
            if x1 > x0:
                canvas[y:y + 200, x0:x1] = image[:, x0 - x:x1 - x]
        writer.write(canvas)
    writer.release()


@pytest.mark.requires_model
def test_two_performers_crossing_and_one_returning_stay_on_their_avatars(tmp_path):
    video = tmp_path / "two.avi"
    two_performers_video(video)
    out = {seat: tmp_path / f"{seat}.jsonl" for seat in ("left", "right")}
    spec = {"version": 1, "mode": "offline", "nodes": [
        {"id": "src", "type": "source.video", "config": {"path": str(video)}},
        {"id": "mesh", "type": "landmarks.facemesh", "inputs": {"frame": "src.frame"}, "config": {"max_faces": 2}},
        {"id": "expr", "type": "regressor.blendshapes", "inputs": {"landmarks": "mesh.landmarks"}},
        *({"id": seat, "type": "mapper.rename", "inputs": {"expression": "expr.expression"},
           "config": {"preset": "arkit", "face": seat}} for seat in out),
        *({"id": f"{seat}_out", "type": "sink.jsonl", "inputs": {"in": f"{seat}.weights"},
           "config": {"path": str(path)}} for seat, path in out.items())]}
    assert build_graph(spec).run().exit_code == 0
    jaw = {seat: np.array([json.loads(line)["value"]["jawOpen"] for line in path.read_text().splitlines()])
           for seat, path in out.items()}
    assert len(jaw["left"]) == len(jaw["right"]) == 150
    assert jaw["left"].max() < 0.1                    # the calm face all along, on the right half after frame 30
    assert (jaw["right"][:60] > 0.3).all()            # the open jaw while crossing to the left
    assert (jaw["right"][85:105] == 0).all()          # gone: no face (face=False, zeros; filter.hold eases)
    assert (jaw["right"][125:] > 0.3).all()           # back, with a new track id: the same seat again
