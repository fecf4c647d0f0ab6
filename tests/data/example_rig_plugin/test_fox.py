"""The example plugin's own test: one call of facegraph's harness runs its node on a list."""

import pytest

from facegraph.values.face import Expression, FaceExpression
from facegraph.engine.testing import run_node
from facegraph_example_rig.nodes import FoxMapper

SHAPES = ("jawOpen", "mouthSmileLeft", "mouthSmileRight", "browInnerUp", "eyeBlinkLeft", "eyeBlinkRight")


def test_the_fox_opens_its_mouth_and_raises_its_ears():
    face = Expression((FaceExpression(SHAPES, [0.5, 0.0, 0.0, 0.4, 0.0, 0.0]),), "mediapipe.blendshapes52")
    run = run_node(FoxMapper, {}, [face], input_type="Expression")
    assert run.exit_code == 0
    fox = run.values[0].as_dict()
    assert fox == pytest.approx({"Fox_MouthOpen": 0.6, "Fox_Grin": 0.0, "Fox_EarsUp": 0.6, "Fox_Blink": 0.0})
