"""The real tracker (plugins/face, MediaPipe-equivalent) finds the facs50 sample rig and reads its shapes."""

import numpy as np
import pytest

from facegraph.plugins.rigs.render import Renderer
from facegraph.plugins.rigs.rig import load_rig
from tests.support import FACS50
from tests.support.face import model_ready



@pytest.fixture(scope="module")
def setup():
    model_ready()
    from facegraph.values.arkit import NAMES
    from facegraph.plugins.face.mediapipe.pipeline import FaceLandmarker

    rig = load_rig(FACS50)
    tracker = FaceLandmarker(threads=1, tracking=False, pose=False)
    renderer = Renderer.for_rig(rig, 256)

    def scores(weights):
        faces = tracker.process(renderer.render(weights))
        return dict(zip(NAMES, faces[0].blendshapes.tolist())) if faces else None

    return rig, scores


def test_detection_rate_on_random_rule_abiding_weights(setup):
    rig, scores = setup
    rng = np.random.default_rng(7)
    found = total = 0
    while total < 40:
        w = np.zeros(len(rig.names), np.float32)
        k = int(rng.integers(1, 6))
        w[rng.choice(len(w), k, replace=False)] = rng.uniform(0.2, 1.0, k)
        if rig.violations(w):
            continue
        total += 1
        found += scores(w) is not None
    assert found / total >= 0.95, f"tracker found the face in {found}/{total} renders"


@pytest.mark.parametrize("shape, coefficient, rise", [
    ("AU26", "jawOpen", 0.3), ("AU27", "jawOpen", 0.4), ("AU12_L", "mouthSmileLeft", 0.3),
    ("AU12_R", "mouthSmileRight", 0.3), ("AU43_L", "eyeBlinkLeft", 0.2), ("AU18", "mouthPucker", 0.5),
    ("gazeLeft", "eyeLookOutLeft", 0.4), ("gazeRight", "eyeLookOutRight", 0.4), ("AU1_L", "browInnerUp", 0.1),
    ("AU20_L", "mouthStretchLeft", 0.15),
])
def test_tracker_blendshapes_respond_to_the_rig_shapes(setup, shape, coefficient, rise):
    rig, scores = setup
    neutral = scores(np.zeros(len(rig.names)))
    moved = scores(np.eye(len(rig.names))[rig.names.index(shape)])
    assert neutral is not None and moved is not None
    assert moved[coefficient] - neutral[coefficient] > rise, (shape, coefficient, neutral[coefficient], moved[coefficient])
