"""VTube Studio's FaceAngleX/Y/Z signs, from rendered turned, nodded and tilted heads through the real tracker.

Live2D's standard parameters (docs.live2d.com, "Standard Parameter List"): ParamAngleX "+ turns to the
right of the screen", ParamAngleY "+ turns the face up", ParamAngleZ "+ to the right of the screen"; VTube
Studio's default model setup maps FaceAngleX/Y/Z onto them one to one. facegraph's documented default is
not mirrored (the avatar turns and tilts to the same side as the performer, docs/io.md), so:

- the face turned toward the subject's left (a render turned toward the image's right) gives FaceAngleX > 0
  (the model turns to its own left, the screen's right);
- the face nodding down gives FaceAngleY < 0;
- the head tilted toward the subject's right shoulder (a render rolled counter-clockwise in the image)
  gives FaceAngleZ < 0 (the model's head top toward its own right, the screen's left);
- filter.mirror in front of the sink turns X and Z round and leaves Y.
"""

from __future__ import annotations

import pytest

from facegraph.engine.testing import run_node
from facegraph.plugins.rigs.render import Renderer
from facegraph.plugins.rigs.rig import load_rig
from facegraph.plugins.rigs.view import View
from facegraph.plugins.sinks.vtubestudio import SCORES, parameters
from facegraph.values.weights import Weights
from tests.support import FACS50

pytestmark = pytest.mark.requires_model


@pytest.fixture(scope="module")
def read_pose():
    from facegraph.plugins.face.mediapipe.pipeline import FaceLandmarker
    from facegraph.plugins.face.regressor_blendshapes import pose_from_matrix

    rig = load_rig(FACS50)
    renderer = Renderer.for_rig(rig, 256)
    tracker = FaceLandmarker(threads=1, tracking=False)

    def read(view: View):
        face, = tracker.process(renderer.render(rig.weights_vector({}), view))
        return pose_from_matrix(face.matrix)[0]

    return read


def angles(pose) -> tuple[float, float, float]:
    found, values = parameters(Weights(("jawOpen",), [0.0], pose=pose), {s: 0.0 for s in SCORES})
    assert found
    return values["FaceAngleX"], values["FaceAngleY"], values["FaceAngleZ"]



@pytest.mark.parametrize("view, sign", [
    (View(yaw=15), (+1, 0, 0)),      # turned toward the subject's left
    (View(pitch=15), (0, -1, 0)),    # nodding down
    (View(roll=15), (0, 0, -1)),     # tilted toward the subject's right shoulder
    (View(roll=-15), (0, 0, +1)),    # ... and toward the left one
])
def test_each_angle_has_the_sign_live2d_wants_for_an_unmirrored_avatar(read_pose, view, sign):
    x, y, z = angles(read_pose(view))
    frontal = angles(read_pose(View()))
    for value, rest, expected, name in zip((x, y, z), frontal, sign, ("FaceAngleX", "FaceAngleY", "FaceAngleZ")):
        moved = value - rest
        if expected:
            assert expected * moved > 6, f"{name}: {value:.1f} (frontal {rest:.1f})"
        else:
            assert abs(moved) < 4, f"{name} moved {moved:.1f} for a pure {view}"


def test_filter_mirror_makes_yaw_and_roll_a_mirror_image_and_keeps_pitch(read_pose):
    pose = read_pose(View(yaw=15, pitch=10, roll=15))
    mirrored = run_node("filter.mirror", {}, [Weights(("jawOpen",), [0.0], pose=pose)]).values[0].pose
    (x, y, z), (mx, my, mz) = angles(pose), angles(mirrored)
    assert x > 5 and z < -5 and mx == pytest.approx(-x, abs=1e-3) and mz == pytest.approx(-z, abs=1e-3)
    assert my == pytest.approx(y, abs=1e-3)
