"""regressor.blendshapes: 52 named scores, head pose, refined port type, JSON form."""

from __future__ import annotations

import json

import numpy as np
import pytest

from facegraph.engine import GraphError, Input, Node, build_graph
from facegraph.values.face import Expression, FaceLandmarks, Landmarks
from facegraph.values.ports import EXPRESSION
from facegraph.engine.testing import TESTING_TYPES, run_graph, source, stamped
from facegraph.values.arkit import NAMES
from tests.support.face import model_ready, portrait, rotate


@pytest.fixture(scope="module", autouse=True)
def model():
    return model_ready()


NODES = [{"id": "mesh", "type": "landmarks.facemesh", "inputs": {"frame": "src.out"}, "config": {"tracking": False}},
         {"id": "expr", "type": "regressor.blendshapes", "inputs": {"landmarks": "mesh.landmarks"}}]


def expressions(frames):
    run = run_graph([source("src", stamped(frames), "Frame"), *NODES], "expr.expression")
    values = run.values
    assert run.exit_code == 0
    return values


def test_52_named_scores_and_a_pose():
    (expr,) = expressions([portrait()])
    assert isinstance(expr, Expression) and expr.regressor == "mediapipe.blendshapes52"
    face = expr.faces[0]
    assert face.names == NAMES and face.names[0] == "_neutral" and face.names[25] == "jawOpen"
    assert ((face.values >= 0) & (face.values <= 1)).all()
    scores = face.as_dict()
    assert scores["jawOpen"] < 0.2 and scores["mouthSmileLeft"] > 0.2   # a closed-mouth smile
    pose = face.pose
    assert abs(pose.yaw) < 30 and abs(pose.roll) < 15
    np.testing.assert_allclose(pose.rotation @ pose.rotation.T, np.eye(3), atol=1e-5)
    assert pose.translation[2] < -10          # in front of the camera, in cm (camera looks down -z)


def test_pose_follows_mirroring_and_rotation():
    image = portrait()
    base, mirrored, tilted = expressions([image, np.ascontiguousarray(image[:, ::-1]), rotate(image, 20)])
    b, m, t = (e.faces[0].pose for e in (base, mirrored, tilted))
    assert m.yaw == pytest.approx(-b.yaw, abs=3) and m.roll == pytest.approx(-b.roll, abs=3)
    assert abs(abs(t.roll - b.roll) - 20) < 3
    left, right = base.faces[0].as_dict(), mirrored.faces[0].as_dict()
    assert right["eyeBlinkRight"] == pytest.approx(left["eyeBlinkLeft"], abs=0.05)


def test_json_form_is_the_documented_one():
    (expr,) = expressions([portrait()])
    data = json.loads(json.dumps(expr.to_json()))
    face = data["faces"][0]
    assert set(face) == {"track_id", "values", "pose"} and len(face["values"]) == 52
    assert set(face["pose"]) == {"yaw", "pitch", "roll", "translation"} and len(face["pose"]["translation"]) == 3


def test_empty_landmarks_give_an_empty_expression_and_bad_ones_are_counted():
    empty = Landmarks((), (640, 480))
    bad = Landmarks((FaceLandmarks(np.zeros((68, 3)), 1.0),), (640, 480))
    run = run_graph([source("src", stamped([empty, bad, empty]), "Landmarks"), 
        {"id": "expr", "type": "regressor.blendshapes", "inputs": {"landmarks": "src.out"}}], "expr.expression")
    values = run.values
    assert [v.faces for v in values] == [(), ()]
    assert run.stats.nodes["expr"].errors == 1


class NeedsDeep3D(Node):
    """A consumer trained on Deep3D coefficients."""

    type_name = "test.needs_deep3d"
    inputs = {"expression": Input(EXPRESSION.of("deep3d.exp64"))}

    def process(self, packets):
        return None


def test_a_consumer_of_another_coefficient_set_is_refused_at_validation():
    spec = {"version": 1, "nodes": [
        source("src", [], "Frame"),
        *NODES,
        {"id": "map", "type": "test.needs_deep3d", "inputs": {"expression": "expr.expression"}}]}
    with pytest.raises(GraphError, match=r"expected Expression\[deep3d.exp64\], found "
                                         r"Expression\[mediapipe.blendshapes52\]"):
        build_graph(spec, extra_types=[*TESTING_TYPES, NeedsDeep3D])
