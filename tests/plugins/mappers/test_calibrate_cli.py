"""`facegraph calibrate GRAPH --name NAME` on a video file of a face doing the routine (rendered here, real face mesh)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from tests.support import REPO
FPS = 8   # frames a second of the clip: 1/8 s is exact, so the routine's phase edges fall on frames
pytestmark = pytest.mark.requires_model


def routine_video(path: Path, steps: list[str], rig: str = "facs50") -> None:
    """A varied face (rigs/people.py, the performer stream) holding a neutral (3.25 s: the 1 s countdown, the
    regressor's 4-frame capture, a 1 s hold), then each step for 2 s (countdown + hold), paced as the routine asks."""
    from facegraph.plugins.mappers.poses import poses_for
    from facegraph.plugins.rigs.people import PERFORMER_STREAM, varied_person
    from facegraph.plugins.rigs.render import Renderer
    from facegraph.plugins.rigs.rig import load_rig

    loaded = load_rig(REPO / f"graphs/rigs/{rig}/rig.yaml")
    renderer = Renderer.for_rig(loaded, 256)
    person = varied_person(renderer.geometry, 2, 1.0, PERFORMER_STREAM)
    poses = {p.name: p for p in poses_for(loaded.shapes)}
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), FPS, (256, 256))

    def put(weights, frames):
        image = renderer.render_vertices(person.deformed(renderer.geometry, np.asarray(weights, np.float32)),
                                         colors=person.colors)
        for _ in range(frames):
            writer.write(image)

    put(np.zeros(len(loaded.names)), 26)
    for step in steps:
        if step == "no face":
            for _ in range(2 * FPS):
                writer.write(np.full((256, 256, 3), 90, np.uint8))
        else:
            put(poses[step].weights(len(loaded.names), 0.9), 2 * FPS)
    put(np.zeros(len(loaded.names)), FPS)
    writer.release()


@pytest.fixture
def graph(write_graph, tmp_path):
    return write_graph(f"""
        version: 1
        mode: offline       # the clip's own clock, every frame: the routine meets the clip's poses where they are
        nodes:
          - {{id: cam, type: source.video, config: {{path: {tmp_path / 'clip.avi'}}}}}
          - {{id: mesh, type: landmarks.facemesh, inputs: {{frame: cam.frame}}, config: {{max_faces: 1, mirror: true}}}}
          - id: expr
            type: regressor.appearance
            inputs: {{frame: cam.frame, landmarks: mesh.landmarks}}
            config: {{pose: false, frames: 4}}
          - id: rig
            type: mapper.mlp
            inputs: {{expression: expr.expression}}
            config: {{model: {REPO / 'graphs/rigs/facs50/mapper.onnx'}}}
          - {{id: out, type: sink.csv, inputs: {{weights: rig.weights}}, config: {{path: {tmp_path / 'out.csv'}, overwrite: true}}}}
        """)


def weights(path: Path) -> np.ndarray:
    with path.open() as f:
        rows = list(csv.reader(f))
    header = rows[0]
    first = next(i for i, name in enumerate(header) if name.startswith("AU"))
    return np.array([[float(v) for v in row[first:]] for row in rows[1:]])


def test_the_cli_routine_on_a_video_saves_a_calibration_that_changes_the_mapper(cli, graph, tmp_path):
    routine_video(tmp_path / "clip.avi", ["jaw open", "no face", "smile"])
    folder = tmp_path / "calibrations"
    code, out, err = cli("calibrate", graph, "--name", "me", "--poses", "jaw open", "smile", "--countdown", "1",
                         "--hold", "1", "--dir", folder)
    assert code == 0, err
    lines = out.splitlines()
    assert lines[1] == "[1/3] Relax your face and look at the camera - in 1 s"
    assert "  smile: the face was seen in 0 of 8 frames; once more" in lines
    assert "[3/3] Smile broadly, both corners up (again) - in 1 s" in lines
    assert lines[-1] == (f"use it: facegraph run {graph} --set expr.calibration=me --set expr.dir={folder} "
                         f"--set rig.calibration=me --set rig.dir={folder}")
    saved = json.loads((folder / "me.mapper.json").read_text())
    assert [p["pose"] for p in saved["poses"]] == ["neutral", "jaw open", "smile"]
    assert (folder / "me.json").is_file()           # the regressor's neutral, captured in the routine's neutral
    runs = {}
    for name, extra in (("plain", []), ("calibrated", ["--set", "rig.calibration=me"])):
        code, _, err = cli("run", graph, "--quiet", "--set", "expr.calibration=me", "--set", f"expr.dir={folder}",
                           "--set", f"rig.dir={folder}", *extra, "--set", f"out.path={tmp_path / name}.csv")
        assert code == 0, err
        runs[name] = weights(tmp_path / f"{name}.csv")
    assert runs["plain"].shape == runs["calibrated"].shape
    assert np.abs(runs["plain"] - runs["calibrated"]).max() > 0.02


def old_neutral(folder: Path) -> bytes:
    """A saved neutral of regressor.appearance (the generic face, no look): what an earlier capture left."""
    from facegraph.plugins.face.neutral import generic_neutral
    from facegraph.plugins.face.regressor_appearance import LOOK_NAMES
    from facegraph.plugins.face.regressor_geometry import OFFSET_NAMES
    from facegraph.plugins.calibration import store as store
    values = tuple(float(v) for v in generic_neutral("").reshape(-1)) + (0.0,) * len(LOOK_NAMES)
    path = store.save(store.Calibration("me", OFFSET_NAMES + LOOK_NAMES, values, values, 30), folder)
    return path.read_bytes()


def test_a_routine_cut_short_saves_nothing_and_keeps_the_old_neutral(cli, graph, tmp_path):
    routine_video(tmp_path / "clip.avi", [])   # the clip ends during the first pose
    folder = tmp_path / "calibrations"
    old = old_neutral(folder)
    code, out, err = cli("calibrate", graph, "--name", "me", "--countdown", "1", "--hold", "1", "--dir", folder)
    assert code == 1, err
    assert "calibration not saved: the graph ended at step 2 of 14 (jaw open); the previous calibration is kept" in out, (out, err)
    assert "facegraph: calibrate: the graph ended at step 2" in err
    assert (folder / "me.json").read_bytes() == old
    assert not (folder / "me.mapper.json").exists()


def test_a_graph_without_a_mapper_is_one_line(cli, write_graph):
    path = write_graph("""
        version: 1
        nodes:
          - {id: src, type: source.sine}
          - {id: out, type: sink.null, inputs: {in: src.weights}}
        """, "plain.yaml")
    code, _, err = cli("calibrate", path, "--name", "me")
    assert code != 0 and "calibrate: the graph has no mapper.mlp node to calibrate" in err
    assert "Traceback" not in err
