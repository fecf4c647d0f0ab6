"""The shipped face graphs run end to end: track_video.yaml through the real CLI, image_to_expression.yaml."""

from __future__ import annotations

import json

import pytest

from facegraph.engine import load_graph
from tests.conftest import run_facegraph
from tests.support import REPO
from tests.support.face import model_ready, on_canvas, portrait, write_clip


@pytest.fixture(scope="module", autouse=True)
def model():
    return model_ready()


def test_track_video_gives_one_expression_per_frame(tmp_path):
    image = portrait()
    blank = on_canvas(image[:1, :1], (640, 480), (0, 0))
    frames = [on_canvas(image, (640, 480), (60 + 4 * i, -16 + 2 * i)) for i in range(8)] + [blank] * 2
    clip = write_clip(tmp_path / "clip.avi", frames)
    out = tmp_path / "track.jsonl"
    done = run_facegraph("run", REPO / "graphs" / "track_video.yaml", "--set", f"src.path={clip}",
                         "--set", f"out.path={out}", cwd=REPO)
    assert done.returncode == 0, done.stderr
    lines = [json.loads(line) for line in out.read_text().splitlines()]
    assert [line["seq"] for line in lines] == list(range(10))
    faces = [line["value"]["faces"] for line in lines]
    assert all(len(f) == 1 for f in faces[:8]) and faces[8:] == [[], []]
    first = faces[0][0]
    assert len(first["values"]) == 52 and first["track_id"] == 0
    assert set(first["pose"]) == {"yaw", "pitch", "roll", "translation"}
    assert {f[0]["track_id"] for f in faces[:8]} == {0}


def test_image_to_expression_on_the_built_in_portrait(tmp_path, monkeypatch):
    monkeypatch.chdir(REPO)  # the graph's default input path is relative to the repository
    out = tmp_path / "expr.jsonl"
    result = load_graph(REPO / "graphs" / "image_to_expression.yaml", [f"out.path={out}"]).run()
    assert result.exit_code == 0
    (line,) = [json.loads(x) for x in out.read_text().splitlines()]
    face = line["value"]["faces"][0]
    assert face["values"]["mouthSmileLeft"] > 0.2 and abs(face["pose"]["yaw"]) < 30
