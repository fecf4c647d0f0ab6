"""regressor.mouth_ratios: a third-party stage 1 in one module and one hook.

Three scale-free measures of the mouth from the face mesh's landmarks: how far the lips
part and how wide the mouth is, over the eye-corner distance, and how high the mouth
corners sit relative to the lip centre.
"""

import numpy as np

from facegraph.engine import Field, Schema
from facegraph.values.face import FaceExpression
from facegraph.engine.hookspecs import hookimpl
from facegraph.plugins.face.regressor import FaceInput, Regressor

NAMES = ("lipGap", "mouthWidth", "cornerLift")


class MouthRatios(Regressor):
    """Lip gap, mouth width and corner lift over the eye-corner distance, from 478 landmarks."""

    name = "mouth_ratios"
    needs = ("landmarks",)
    coefficient_set = "example.mouth3"
    config_schema = Schema(gain=Field(float, 1.0, "scale of every ratio", min=0))

    @classmethod
    def names_for(cls, config):
        return NAMES

    def run(self, face: FaceInput) -> FaceExpression:
        p = np.asarray(face.landmarks.points, np.float64)
        eyes = np.linalg.norm(p[33, :2] - p[263, :2])
        if not np.isfinite(eyes) or eyes < 1e-6:
            raise ValueError("eye corners coincide")
        gap = np.linalg.norm(p[13, :2] - p[14, :2]) / eyes
        width = np.linalg.norm(p[61, :2] - p[291, :2]) / eyes
        lift = ((p[13, 1] + p[14, 1]) / 2 - (p[61, 1] + p[291, 1]) / 2) / eyes
        values = self.config.gain * np.array([gap, width, lift])
        return FaceExpression(NAMES, values, None, face.track_id)


@hookimpl
def facegraph_regressors():
    return [MouthRatios]
