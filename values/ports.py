"""The port types of the face domain, registered through the `facegraph_port_types` hook (values/__init__.py)."""

from __future__ import annotations

from facegraph.engine.ports import PortType

WEIGHTS = PortType("Weights", "ordered names + float32 values, in [0, 1] unless stated")
FACES = PortType("Faces", "detected faces per frame: box, 6 keypoints, score, track_id")
LANDMARKS = PortType("Landmarks", "per face N x (x, y, z) points in image pixels, presence, track_id")
# the face mesh's landmark set: Landmarks[mediapipe.478] (landmarks.facemesh, the regressors' input)
LANDMARK_SET = "mediapipe.478"
EXPRESSION = PortType("Expression", "per face ordered coefficient names + values, head pose, track_id")

PORT_TYPES = (WEIGHTS, FACES, LANDMARKS, EXPRESSION)
