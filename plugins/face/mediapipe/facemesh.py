"""The 478-point face mesh on a rotated ROI, and the multi-face tracking loop around it.

Landmark model (face_landmarks_detector_graph.cc): 256x256 crop, no letterbox, border
replicate, values in [0, 1]; output 478 x (x, y, z) in input pixels (/256) and a presence
logit (sigmoid, threshold min_face_presence_confidence = 0.5).

Tracking (face_landmarker_graph.cc, VIDEO mode): each face's next ROI comes from its
landmarks; the detector runs only while fewer than `max_faces` faces are tracked. New
detection ROIs replace an overlapping tracked ROI (IoU > 0.5, as AssociationNormRect-
Calculator prefers the later stream) but the face keeps its track id. With `smoothing`
the output landmarks (not the next crop) go through MediaPipe's One-Euro filter.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from facegraph.engine.inference import Model

from facegraph.plugins.face.mediapipe import bundle
from facegraph.plugins.face.mediapipe import mirror_pairs as pairing
from facegraph.plugins.face.mediapipe.blazeface import Detection
from facegraph.plugins.face.mediapipe.crops import NormRect, detection_roi, image_to_tensor, landmarks_roi, project_from_roi
from facegraph.plugins.face.mediapipe.nms import iou_matrix
from facegraph.plugins.face.mediapipe.landmark_smoothing import LandmarkSmoother
from facegraph.plugins.face.track_ids import TrackIds

INPUT_SIZE = 256
NUM_LANDMARKS = 478


class FaceMesh:
    """Runs the landmark model on one ROI: `(points normalised (478, 3) float64, presence)`.

    With `mirror_index` (mirror.py: the left-right partner of each point) the crop is also read
    flipped and the two readings are averaged: about twice the model's time for a steadier reading.
    Given `flipped_model` (a second instance: a Model is not re-entrant) the flipped reading runs
    on a thread of its own while the other runs here, so the frame waits for one reading, not two;
    `close()` ends that thread. Given `paired_model` (the model resized to a batch of 2) both
    readings go in one call instead: on LiteRT that is faster than two instances side by side,
    which slow each other down (benchmarks/latency.py `mirror_ways_ms`).
    """

    def __init__(self, model: Model, mirror_index: np.ndarray | None = None, flipped_model: Model | None = None,
                 paired_model: Model | None = None):
        self.model = model
        self.mirror_index = mirror_index
        self.paired_model = paired_model if mirror_index is not None else None
        self.flipped_model = flipped_model if mirror_index is not None and paired_model is None else None
        self._beside = None
        if self.flipped_model is not None:
            from concurrent.futures import ThreadPoolExecutor

            self._beside = ThreadPoolExecutor(1, thread_name_prefix="facemesh-mirror")

    @property
    def mirror(self) -> bool:
        return self.mirror_index is not None

    def close(self) -> None:
        if self._beside is not None:
            self._beside.shutdown(wait=True)
            self._beside = None

    def __call__(self, frame: np.ndarray, roi: NormRect) -> tuple[np.ndarray, float]:
        h, w = frame.shape[:2]
        tensor, _ = image_to_tensor(frame, roi.to_pixels(w, h), INPUT_SIZE, (0.0, 1.0),
                                    letterbox=False, border_zero=False)
        if self.paired_model is not None:
            landmarks, presence = self._read_pair(tensor)
        else:
            landmarks, presence = self._read(tensor)
        raw = landmarks / INPUT_SIZE
        logit = float(presence)
        probability = 1.0 / (1.0 + math.exp(-min(max(logit, -80.0), 80.0)))
        return project_from_roi(raw, roi, w, h), probability

    def _unflip(self, flipped: np.ndarray) -> np.ndarray:
        """A reading of the flipped crop as the original crop's points (partners swapped, x mirrored)."""
        back = flipped.reshape(NUM_LANDMARKS, 3).astype(np.float64)[self.mirror_index]
        back[:, 0] = INPUT_SIZE - back[:, 0]   # the crop spans [0, 256): x -> 256 - x
        return back

    def _read_pair(self, tensor: np.ndarray) -> tuple[np.ndarray, float]:
        """Both readings in one batch-of-2 call: (averaged points in crop pixels, presence logit)."""
        outputs = self.paired_model.run(np.concatenate([tensor, tensor[:, :, ::-1]]))
        points = outputs[0].reshape(2, -1)
        raw = (points[0].reshape(NUM_LANDMARKS, 3).astype(np.float64) + self._unflip(points[1])) / 2
        return raw, np.ravel(outputs[1])[0]

    def _read(self, tensor: np.ndarray) -> tuple[np.ndarray, float]:
        """One reading, or two (mirror) beside each other or in turn: (points in crop pixels, presence logit)."""
        mirrored = np.ascontiguousarray(tensor[:, :, ::-1]) if self.mirror else None
        beside = self._beside   # once: a close() meanwhile leaves this call its executor or none
        pending = None
        if beside is not None:
            try:
                pending = beside.submit(self.flipped_model.run, mirrored)
            except RuntimeError:   # shut down by close(): read in turn
                pending = None
        outputs = self.model.run(tensor)
        raw = outputs[0].reshape(NUM_LANDMARKS, 3).astype(np.float64)
        if self.mirror:
            flipped = pending.result() if pending is not None else self.model.run(mirrored)
            raw = (raw + self._unflip(flipped[0])) / 2
        return raw, np.ravel(outputs[1])[0]


def load_face_mesh(model: str, threads: int, backend: str, mirror: bool = False, beside: bool = False) -> FaceMesh:
    """The landmark model of bundle `model` as a FaceMesh, reading each crop flipped too with `mirror`.

    With `beside` (a second core is there) the two readings run at once: on LiteRT as one batch of 2
    on twice the threads, on OpenVINO as two instances on threads of their own, each the faster
    way on that runtime (benchmarks/latency.py `mirror_ways_ms`). ValueError (only) when the
    bundle's canonical face has no left-right pairing."""
    pairs = pairing.mirror_index(model) if mirror else None
    single = bundle.load(model, bundle.LANDMARKS, threads, backend)
    if not (mirror and beside):
        return FaceMesh(single, pairs)
    if bundle.backend_for(bundle.LANDMARKS, backend) == "litert":
        return FaceMesh(single, pairs, paired_model=bundle.load(model, bundle.LANDMARKS, 2 * threads, "litert", batch=2))
    return FaceMesh(single, pairs, bundle.load(model, bundle.LANDMARKS, threads, backend))


@dataclass(frozen=True)
class TrackedFace:
    track_id: int
    points: np.ndarray  # (478, 3) normalised to the frame
    presence: float
    roi: NormRect       # the ROI these landmarks were computed in


def _usable(roi: NormRect) -> bool:
    values = (roi.x_center, roi.y_center, roi.width, roi.height, roi.rotation)
    return all(math.isfinite(v) for v in values) and roi.width > 0 and roi.height > 0


class FaceTracker:
    """One `step(frame, detect)` per frame; `detect()` is called only when a face slot is free.

    `detect` returns frame-normalised Detections (their track_id is used for new faces when
    set). With `tracking=False` every frame is handled from fresh detections (IMAGE mode).
    """

    def __init__(self, mesh: FaceMesh, max_faces: int = 1, min_presence: float = 0.5,
                 tracking: bool = True, association_iou: float = 0.5, smoothing: bool = False):
        self.mesh = mesh
        self.max_faces = max_faces
        self.min_presence = min_presence
        self.tracking = tracking
        self.association_iou = association_iou
        self.ids = TrackIds()
        self._tracks: list[tuple[int, NormRect]] = []
        self.detector_calls = 0
        self.smoothing = smoothing and tracking
        self._smoothers: dict[int, LandmarkSmoother] = {}

    def reset(self) -> None:
        self._tracks = []

    def _merge(self, tracks: list[tuple[int, NormRect]], detections: list[Detection],
               w: int, h: int) -> list[tuple[int, NormRect]]:
        merged = list(tracks)
        for det in detections:
            roi = detection_roi(det.box, det.keypoints, w, h)
            if not _usable(roi):
                continue
            boxes = np.array([r.box() for _, r in merged]).reshape(-1, 4)
            overlap = iou_matrix(roi.box()[None], boxes)[0] if len(merged) else np.zeros(0)
            hit = int(np.argmax(overlap)) if overlap.size and overlap.max() > self.association_iou else None
            if hit is not None:
                merged[hit] = (merged[hit][0], roi)   # detection wins the ROI, the face keeps its id
                continue
            used = {tid for tid, _ in merged}
            if det.track_id is not None and det.track_id not in used:
                track_id = det.track_id
                self.ids.reserve(track_id)
            else:
                track_id = self.ids.new_id()
            merged.append((track_id, roi))
        return merged[:self.max_faces]

    def step(self, frame: np.ndarray, detect: Callable[[], list[Detection]],
             t: float | None = None) -> list[TrackedFace]:
        """Landmarks of every face in `frame`; `t` (seconds) is needed for smoothing."""
        h, w = frame.shape[:2]
        tracks = self._tracks if self.tracking else []
        if len(tracks) < self.max_faces:
            self.detector_calls += 1
            tracks = self._merge(tracks, detect(), w, h)
        faces = []
        for track_id, roi in tracks:
            points, presence = self.mesh(frame, roi)
            if presence >= self.min_presence and np.isfinite(points).all():
                faces.append(TrackedFace(track_id, points, presence, roi))
        if self.tracking:
            # the next crop follows the raw landmarks; smoothing only changes what is output
            nxt = [(f.track_id, landmarks_roi(f.points, w, h)) for f in faces]
            self._tracks = [(tid, roi) for tid, roi in nxt if _usable(roi)]
        if self.smoothing and t is not None:
            faces = self._smooth(faces, t, w, h)
        return faces

    def _smooth(self, faces: list[TrackedFace], t: float, w: int, h: int) -> list[TrackedFace]:
        alive = {f.track_id for f in faces}
        for track_id in list(self._smoothers):
            if track_id not in alive:       # a lost face starts afresh, as MediaPipe resets its filter
                del self._smoothers[track_id]
        out = []
        for f in faces:
            smoother = self._smoothers.setdefault(f.track_id, LandmarkSmoother())
            out.append(TrackedFace(f.track_id, smoother(t, f.points, w, h), f.presence, f.roi))
        return out
