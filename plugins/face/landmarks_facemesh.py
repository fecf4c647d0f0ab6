"""landmarks.facemesh: 478 landmarks per face, tracked from frame to frame.

How the detector is skipped while tracking holds: detection on demand inside this node.
With its `faces` input left unconnected the node owns a BlazeFace detector and calls it
only when fewer than `max_faces` faces are tracked (at the start, and after a face is
lost), exactly when MediaPipe's FaceLandmarker graph runs its detector in VIDEO mode;
otherwise each face's crop comes from its landmarks of the previous frame. This is
deterministic and never lags: a back edge to a separate detector node (a side input)
would hold whatever the detector last saw, which in a pipelined offline run may be an
older or newer frame than the one being tracked.

The plain wiring `detector.blazeface` -> `faces` is always correct too: detections then
arrive for every frame (joined by seq) and are used, as above, only when a face slot is
free, so the result equals the unwired node's; only the detector's time is not saved.
`tracking: false` crops every frame from its detections. In image mode (`running_mode`, by
default that of the graph: image when the frames are stills from source.image) every frame is
read alone, as MediaPipe's IMAGE running mode does: detection, no tracking, no smoothing.

Smoothing (on by default while tracking): MediaPipe's VIDEO-mode One-Euro filter on the
output landmarks, timed by each frame's `t` (a file's media time, a camera's capture
time); the next crop still follows the raw landmarks, as in MediaPipe. With `max_faces` > 1
each track has its own filter (MediaPipe does not smooth at all when num_faces > 1).

Track ids: a tracked face keeps its id while its landmarks stay present (with several
faces in view each follows its own landmarks, so ids do not swap); a new face takes the
connected detector's id, or a new one.
"""

from __future__ import annotations

import numpy as np

from facegraph.engine import Field, Input, Node, NodeError, Output, Schema
from facegraph.values.face import FaceLandmarks, Landmarks
from facegraph.engine.ports import FRAME
from facegraph.values.ports import FACES, LANDMARKS, LANDMARK_SET

from facegraph.plugins.face.mediapipe import bundle
from facegraph.plugins.face.mediapipe.blazeface import BlazeFace, Detection
from facegraph.plugins.face.fields import inference_fields, resolve_running_mode, running_mode_field
from facegraph.plugins.face.mediapipe.crops import check_frame
from facegraph.plugins.face.mediapipe.facemesh import FaceTracker, load_face_mesh
from facegraph.plugins.face.mediapipe.mirror_pairs import usable_cores


class FaceMeshNode(Node):
    """478 face landmarks per face (MediaPipe face mesh), tracked; runs its own detector when needed.

    Points are frame pixels (z toward the viewer, scaled like x). Leave `faces` unconnected
    for the fastest graph (detection on demand), or connect a detector.blazeface.
    """

    type_name = "landmarks.facemesh"
    inputs = {"frame": Input(FRAME, "image: BGR, gray or BGRA uint8"),
              "faces": Input(FACES, "detections to start tracks from (optional)", optional=True)}
    outputs = {"landmarks": Output(LANDMARKS.of(LANDMARK_SET), "478 points per face; empty when none")}
    config_schema = Schema(
        max_faces=Field(int, 1, "at most this many faces tracked", min=1, max=32),
        tracking=Field(bool, True, "crop from the last frame's landmarks; false = from detections every frame"),
        min_presence=Field(float, 0.5, "a face whose presence drops below this is lost", min=0, max=1),
        smoothing=Field(bool, True, "MediaPipe's One-Euro landmark smoothing while tracking (uses packet t)"),
        running_mode=running_mode_field(),
        mirror=Field(bool, False, "also read each face flipped left-right and average the two readings: "
                                  "steadier landmarks for twice the model's CPU time, at once with a second core "
                                  "(LiteRT: one batch of 2 on twice the threads; OpenVINO: two instances side by "
                                  "side); what `rig train` trains on"),
        min_score=Field(float, 0.5, "detection confidence of the built-in detector (faces unconnected)",
                        min=0, max=1),
        **inference_fields(),
    )

    def open(self, ctx):
        super().open(ctx)
        c = self.config
        video = resolve_running_mode(c, ctx) == "video"
        try:
            # with a second core, the flipped reading runs beside the other: a frame waits for one reading
            # (threads 0 already gives each reading every core)
            mesh = load_face_mesh(c.model, c.threads, c.backend, c.mirror, beside=c.threads > 0 and usable_cores() > 1)
        except ValueError as exc:   # a bundle whose canonical face is not left-right symmetric
            raise NodeError(f"config 'mirror': {exc}") from None
        self.tracker = FaceTracker(mesh, c.max_faces, c.min_presence, c.tracking and video,
                                   smoothing=c.smoothing and video)
        # loaded here, not on the first frame, so a live graph's first frame is not late
        self._detector = None if "faces" in ctx.connected else BlazeFace(
            bundle.load(c.model, bundle.DETECTOR, c.threads, c.backend), c.min_score, max_faces=c.max_faces)

    def process(self, packets):
        packet = packets["frame"]
        frame = check_frame(packet.value)
        h, w = frame.shape[:2]
        wired = packets.get("faces")

        def detect() -> list[Detection]:
            """Called by the tracker only when a face slot is free."""
            if wired is None:
                return self._detector.detect(frame) if self._detector else []
            scale = np.array([w, h, w, h], np.float64)
            return [Detection(f.score, f.box / scale, f.keypoints / scale[:2], f.track_id)
                    for f in wired.value.faces]

        faces = self.tracker.step(frame, detect, packet.t)
        scale = np.array([w, h, w], np.float64)
        mirrored = self.config.mirror
        return Landmarks(tuple(FaceLandmarks(f.points * scale, f.presence, f.track_id, mirrored) for f in faces),
                         (w, h))

    def close(self):
        tracker = getattr(self, "tracker", None)
        if tracker is not None:
            tracker.mesh.close()
        super().close()
