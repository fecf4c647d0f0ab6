"""mapper.vrm: the 52 scores as VRM 0.x / 1.0 preset expressions, by the documented formulas."""

from __future__ import annotations

import numpy as np
import pytest

from facegraph.engine.errors import GraphError
from facegraph.values.face import Expression, FaceExpression
from facegraph.engine.testing import run_graph, run_node, source
from facegraph.values.arkit import NAMES
from facegraph.plugins.mappers.vrm import VRM0, VRM1, VrmMapper
from tests.support.mappers import SPEC_VRM0, mapper_graph

SPEC_VRM1 = ["blink", "blinkLeft", "blinkRight", "aa", "ih", "ou", "ee", "oh", "happy", "angry", "sad", "relaxed",
             "surprised"]


def face(**scores):
    unknown = set(scores) - set(NAMES)
    assert not unknown, unknown
    return Expression((FaceExpression(NAMES, [scores.get(n, 0.0) for n in NAMES]),), "mediapipe.blendshapes52")


def mapped(preset, *expressions):
    return [dict(zip(w.names, w.values.tolist())) for w in
            run_node(VrmMapper, {"preset": preset}, list(expressions), input_type="Expression").values]


def test_names_are_the_specifications():
    assert list(VRM0) == SPEC_VRM0 and list(VRM1) == SPEC_VRM1
    v0, = mapped("vrm0", face())
    v1, = mapped("vrm1", face())
    assert list(v0) == SPEC_VRM0 and list(v1) == SPEC_VRM1
    assert not any(v0.values()) and not any(v1.values())        # neutral face: every preset at rest


def test_blink_splits_into_both_eyes_and_the_rest_of_one():
    v, = mapped("vrm0", face(eyeBlinkLeft=0.9, eyeBlinkRight=0.6))
    assert v["Blink"] == pytest.approx(0.6) and v["Blink_L"] == pytest.approx(0.3) and v["Blink_R"] == 0.0
    assert v["Blink"] + v["Blink_L"] == pytest.approx(0.9)      # never over-closes the left eye


@pytest.mark.parametrize("scores, top", [
    ({"jawOpen": 0.8}, "aa"),
    ({"mouthPucker": 0.8}, "ou"),
    ({"mouthFunnel": 0.5, "jawOpen": 0.4}, "oh"),
    ({"mouthStretchLeft": 0.7, "mouthStretchRight": 0.7}, "ih"),
    ({"mouthSmileLeft": 0.8, "mouthSmileRight": 0.8}, "happy"),
    ({"mouthSmileLeft": 0.8, "mouthSmileRight": 0.8, "eyeSquintLeft": 0.9, "eyeSquintRight": 0.9}, "relaxed"),
    ({"browDownLeft": 0.8, "browDownRight": 0.8}, "angry"),
    ({"mouthFrownLeft": 0.7, "mouthFrownRight": 0.7, "browInnerUp": 0.5}, "sad"),
    ({"eyeWideLeft": 0.9, "eyeWideRight": 0.9, "browInnerUp": 0.9, "jawOpen": 0.3}, "surprised"),
])
def test_each_expression_wins_on_its_own_face(scores, top):
    v, = mapped("vrm1", face(**scores))
    assert max(v, key=v.get) == top, v
    assert all(0.0 <= x <= 1.0 for x in v.values())


def test_joy_and_fun_partition_the_smile():
    v, = mapped("vrm0", face(mouthSmileLeft=0.6, mouthSmileRight=0.8, eyeSquintLeft=0.3, eyeSquintRight=0.3))
    assert v["Fun"] == pytest.approx(0.3) and v["Joy"] + v["Fun"] == pytest.approx(0.7)


def test_unknown_preset_is_one_line_with_the_nearest_name():
    with pytest.raises(GraphError) as err:
        mapper_graph("mapper.vrm", {"preset": "vrm10"}, "vrm")
    assert "\n" not in str(err.value) and "did you mean 'vrm1'" in str(err.value) and "node 'vrm'" in str(err.value)


def test_an_expression_without_the_scores_is_a_counted_error():
    bad = Expression((FaceExpression(("p000x", "p000y"), [0.1, 0.2]),), "facegraph.geometry478")
    spec = {"version": 1, "mode": "offline", "nodes": [
        source("src", [bad], "Expression"),
        {"id": "vrm", "type": "mapper.vrm", "inputs": {"expression": "src.out"}},
        {"id": "out", "type": "testing.collect", "inputs": {"in": "vrm.weights"}}]}
    result = run_graph(spec)
    assert result.stats.nodes["vrm"].errors == 1


def test_capitalised_score_names_are_matched():
    names = tuple(n[0].upper() + n[1:] for n in NAMES)
    expr = Expression((FaceExpression(names, np.where(np.array(names) == "JawOpen", 0.7, 0.0)),), "llf")
    v, = mapped("vrm0", expr)
    assert v["A"] == pytest.approx(0.7)
