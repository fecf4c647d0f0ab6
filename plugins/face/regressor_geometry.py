"""regressor.geometry: the geometric stage 1, a "landmark 3DMM" of the face mesh's 478 points.

Each face's landmarks are fitted onto a neutral face by a 3D similarity on points that
expressions move little (alignment.py), and the offsets from that neutral are the expression:
the alignment removes head pose and distance, the neutral removes identity. Offsets are in
percent of the neutral's size (RMS radius of the stable points), 1,434 values named
p000x, p000y, p000z, ... p477z; `scores: true` appends MediaPipe's 52 blendshape scores.

The neutral reference, in order of precedence:
1. `captured`: a neutral captured from the performer (at start with `capture: true`, or on an
   OSC message to `osc_address` at `osc_host:osc_port`), saved by `calibration` name in the
   calibration store and loaded from it on the next run;
2. `image`: the face in `neutral_image` (e.g. the rig's neutral render, to score a mapper on
   renders of the rig: `facegraph rig render RIG -o neutral.png`), read as the incoming landmarks
   were (with the face mesh's mirror averaging when they are `mirrored`);
3. `estimated` (video mode, `estimate: true`): the per-coordinate median of the faces of the
   last 600 frames (one in four), used once 29 were seen: the performer's resting face, with no
   capture;
4. `fitted` (`still_neutral: true`, the default): the face's own neutral fitted from the one image,
   identity apart from expression (still_neutral.py); image mode (stills) keeps no state across
   images, so a still with neither 1 nor 2 is read so; with `still_neutral: false`, `generic`:
   MediaPipe's canonical face (neutral.py).
Each face's meta["neutral"] says which was used; changes are logged.
"""

from __future__ import annotations

import logging
import os

import numpy as np

from facegraph.engine import ConfigError, Field, NodeError, Schema
from facegraph.values.face import FaceExpression
from facegraph.plugins.calibration import store as store
from facegraph.plugins.face.mediapipe import bundle
from facegraph.plugins.face.alignment import POINTS, CanonicalFrame, check_points
from facegraph.values.arkit import NAMES as SCORE_NAMES
from facegraph.plugins.face.mediapipe.blendshapes import Blendshapes
from facegraph.plugins.face.regressor_blendshapes import HeadPose
from facegraph.plugins.face.fields import inference_fields
from facegraph.plugins.face.neutral import NeutralEstimate, generic_neutral
from facegraph.plugins.face.regressor import VIDEO, FaceInput, Regressor

log = logging.getLogger("facegraph")

SET_NAME = "facegraph.geometry478"
MIRRORED_STREAM = ", mirror-averaged"   # in a captured calibration's stream: its faces were read so
WITH_SCORES = "facegraph.geometry478+blendshapes52"
OFFSET_NAMES = tuple(f"p{i:03d}{axis}" for i in range(POINTS) for axis in "xyz")
PERCENT = 100.0   # offsets in percent of face size: values of order 1, readable in a take file
MAX_TRACKS = 16   # running estimates kept at once (one per track id)


class GeometryRegressor(Regressor):
    """Landmark offsets from a neutral face, pose-aligned and size-normalised (1,434 values) + head pose.

    Neutral: a captured one (`calibration`), `neutral_image`, a running estimate (video mode)
    or the generic face; meta["neutral"] says which. `scores: true` adds the 52 blendshape scores.
    """

    name = "geometry"
    needs = ("landmarks",)
    coefficient_set = SET_NAME
    takes_neutral = True
    config_schema = Schema(
        neutral_image=Field(str, "", "an image of the neutral face to use as the reference (e.g. the rig's "
                                     "neutral render); empty: captured, estimated or generic", file="read"),
        calibration=Field(str, "", "name of a captured neutral in the calibration store: loaded when saved, "
                                   "written by a capture", check=lambda v: store.check_name(v) if v else None),
        dir=Field(str, "", "calibrations folder; default: calibrations/ under the user's data dir"),
        capture=Field(bool, False, "capture the neutral at start (needs `calibration`)"),
        frames=Field(int, 30, "faces a capture takes (their median is the neutral)", min=1),
        estimate=Field(bool, True, "video mode without a captured or image neutral: estimate it from the stream"),
        still_neutral=Field(bool, True, "with no captured, image or estimated neutral: fit the face's own neutral "
                                        "from the one image (identity apart from expression) instead of the "
                                        "generic face"),
        scores=Field(bool, False, "append MediaPipe's 52 blendshape scores to the offsets"),
        osc_port=Field(int, None, "listen for a capture trigger on this UDP port (none: no listener)",
                       min=0, max=65535),
        osc_host=Field(str, "127.0.0.1", "address the trigger listener binds"),
        osc_address=Field(str, "/facegraph/neutral", "OSC address that starts a capture"),
        pose=Field(bool, True, "also fit the head pose"),
        **inference_fields(),
    )

    @classmethod
    def check_config(cls, config) -> None:
        if (config.capture or config.osc_port is not None) and not config.calibration:
            raise ConfigError("calibration", "a capture (capture: true or osc_port) needs a calibration name "
                                             "to save it under, found ''")
        if config.neutral_image and not os.path.isfile(config.neutral_image):
            raise ConfigError("neutral_image", f"no such file {config.neutral_image!r}")
        if not config.osc_address.startswith("/"):
            raise ConfigError("osc_address", f"expected an OSC address starting with '/', found "
                                             f"{config.osc_address!r}")

    @classmethod
    def set_name(cls, config) -> str:
        return WITH_SCORES if config.scores else SET_NAME

    @classmethod
    def names_for(cls, config) -> tuple[str, ...]:
        return OFFSET_NAMES + tuple(SCORE_NAMES) if config.scores else OFFSET_NAMES

    def __init__(self, config, mode=VIDEO, node_id=""):
        super().__init__(config, mode, node_id)
        c = config
        self.label = f"node '{node_id}'" if node_id else "regressor.geometry"
        self._names = self.names_for(c)   # once: a frame's FaceExpression shares this tuple
        self.generic = CanonicalFrame(generic_neutral(c.model))
        self.still = None   # the still-neutral model, loaded when first needed (with no other neutral)
        self.fixed: tuple[str, CanonicalFrame] | None = None
        self._image_mirrored: CanonicalFrame | None = None   # neutral_image read with mirror averaging
        # a subclass's neutral-referenced extra values (look()): the fixed neutral's, and the mirrored image's
        self.fixed_look: np.ndarray | None = None
        self._image_mirrored_look: np.ndarray | None = None
        self._captured_mirrored: bool | None = None   # how the captured neutral's faces were read
        self._warned_reading = False
        self.estimates: dict[int, tuple[NeutralEstimate, CanonicalFrame | None]] = {}
        self.look_estimates: dict[int, NeutralEstimate] = {}
        self.capturing: list[np.ndarray] | None = [] if c.capture else None
        self.captures = 0
        self.capturing_looks: list[np.ndarray] = []
        self.folder = store.calibrations_dir(c.dir)
        self.scores = Blendshapes(bundle.load(c.model, bundle.BLENDSHAPES, c.threads, c.backend)) if c.scores else None
        self.pose = HeadPose(c.model) if c.pose else None
        self.trigger = None
        if c.calibration and not c.capture:
            self._load_calibration()
        if self.fixed is None and c.neutral_image:
            try:   # both readings at start: whichever the landmarks come with, no frame waits for a read
                once, averaged, image = neutral_readings(c.neutral_image, c.model)
                self.fixed = ("image", CanonicalFrame(once))
                self._image_mirrored = CanonicalFrame(averaged)
                self.fixed_look = self.look(image, once)
                self._image_mirrored_look = self.look(image, averaged)
            except ValueError as exc:
                raise NodeError(f"config 'neutral_image': {exc}") from None
        if c.osc_port is not None:
            from facegraph.plugins.calibration.trigger import OscTrigger

            try:
                self.trigger = OscTrigger(c.osc_host, c.osc_port, c.osc_address, node_id or "geometry")
            except OSError as exc:
                raise NodeError(f"config 'osc_port': cannot listen on {c.osc_host}:{c.osc_port}: "
                                f"{exc.strerror or exc}") from None
        if node_id:  # in a graph; Stage1 (training) sets the rig's neutral next
            log.info("%s: neutral reference: %s", self.label, self.fixed[0] if self.fixed else
                     (f"{self._fallback()} until 29 faces are seen, then estimated" if self._estimating()
                      else self._fallback()))

    def _fallback(self) -> str:
        return "fitted from each face (still_neutral)" if self.config.still_neutral else "generic"

    def _estimating(self) -> bool:
        return self.config.estimate and self.mode == VIDEO

    def _load_calibration(self) -> None:
        try:
            saved = store.load(self.folder, self.config.calibration)
        except store.CalibrationFileError as exc:
            if store.calibration_path(self.folder, self.config.calibration).exists():
                raise NodeError(str(exc)) from None
            return  # not captured yet: the other references apply until a capture
        names = tuple(saved.names)
        extra = names[len(OFFSET_NAMES):]   # regressor.appearance's capture: the look follows (ignored here)
        if names[:len(OFFSET_NAMES)] != OFFSET_NAMES or (self.look_names and extra not in ((), self.look_names)):
            raise NodeError(f"calibration '{saved.name}' holds {len(saved.names)} values of another stream "
                            f"({saved.stream or 'unknown'}), not a neutral face of {self.name_of_node}")
        values = np.asarray(saved.neutral)
        self.fixed = ("captured", CanonicalFrame(values[:len(OFFSET_NAMES)].reshape(POINTS, 3)))
        if self.look_names and len(names) > len(OFFSET_NAMES):
            self.fixed_look = values[len(OFFSET_NAMES):].astype(np.float32)
        elif self.look_names:   # a neutral captured by regressor.geometry: its look is estimated meanwhile
            log.warning("%s: calibration '%s' holds the neutral's landmarks only; capture it again with this "
                        "node for its appearance (until then: %s)", self.label, saved.name,
                        "estimated from the stream" if self._estimating() else "none")
        self._captured_mirrored = MIRRORED_STREAM in (saved.stream or "")   # captures before mirror: read once

    # --- extra values read against the neutral (regressor.appearance); none here ---------------
    look_names: tuple[str, ...] = ()
    name_of_node = "regressor.geometry"

    def look(self, frame: np.ndarray | None, points: np.ndarray) -> np.ndarray | None:
        """The values a subclass reads from the image besides the landmarks (None: none)."""
        return None

    def use_neutral(self, face: FaceInput) -> None:
        """The rig's neutral render (or a person's) as the reference (training, `rig eval`); ValueError for a face
        it cannot read, the reference unchanged."""
        frame, look = CanonicalFrame(face.landmarks.points), self.look(face.frame, face.landmarks.points)
        self.fixed, self.fixed_look = ("rig", frame), look

    def look_reference(self, label: str, track_id: int, mirrored: bool, own: np.ndarray) -> np.ndarray:
        """The neutral's look for the reference `label`; `own` (the face's) when there is none: no change."""
        if label == "image" and mirrored and self._image_mirrored_look is not None:
            return self._image_mirrored_look
        if label in ("image", "captured", "rig") and self.fixed_look is not None:
            return self.fixed_look
        if label in ("estimated", "captured") and track_id in self.look_estimates:
            current = self.look_estimates[track_id].current()
            if current is not None:
                return current
        return own

    def reference(self, track_id: int, mirrored: bool = False) -> tuple[str, CanonicalFrame]:
        if self.fixed is not None:
            if self.fixed[0] == "image" and mirrored:   # the neutral image read as these landmarks were
                return "image", self._image_mirrored
            return self.fixed
        if self._estimating() and track_id in self.estimates:
            frame = self.estimates[track_id][1]
            if frame is not None:
                return "estimated", frame
        return "generic", self.generic

    def run(self, face: FaceInput) -> FaceExpression:
        points = check_points(face.landmarks.points)
        if self.trigger is not None and self.trigger.take():
            self.capturing, self.capturing_looks = [], []
            log.info("%s: capturing the neutral face: hold still for %d frames", self.label, self.config.frames)
        look = self.look(face.frame, points) if self.look_names else None
        if self.capturing is not None or ((self.fixed is None or (look is not None and self.fixed_look is None))
                                          and self._estimating()):
            if self.capturing is not None:
                self._captured_mirrored = face.landmarks.mirrored
            self._observe(face.track_id, self.generic.align(points)[0], look)
        label, reference = self.reference(face.track_id, face.landmarks.mirrored)
        if label == "generic" and self.config.still_neutral:
            label, reference = "fitted", self.fitted_neutral(points)
        if label == "captured":
            self._check_capture_reading(face.landmarks.mirrored)
        values = (reference.offsets(points) * PERCENT).reshape(-1)
        if look is not None:
            neutral_look = self.look_reference(label, face.track_id, face.landmarks.mirrored, look)
            values = np.concatenate([values, look - neutral_look])
        if self.scores is not None:
            values = np.concatenate([values, self.scores.scores(points)])
        # captures: neutral captures finished in this run, so a routine can tell when offsets follow a new one
        meta = {"neutral": label, "mirrored": face.landmarks.mirrored, "captures": self.captures}
        pose = None
        if self.pose is not None:
            pose, extra = self.pose(points, face.image_size)
            meta.update(extra)
        if not np.isfinite(values).all():
            raise ValueError("the alignment gave non-finite offsets")
        return FaceExpression(self._names, values, pose, face.track_id, meta)

    def fitted_neutral(self, points: np.ndarray) -> CanonicalFrame:
        """This face's own neutral, fitted from its offsets against the generic face (still_neutral.py)."""
        if self.still is None:
            from facegraph.plugins.face.still_neutral import StillNeutral

            self.still = StillNeutral.load()
        generic_offsets = self.generic.offsets(points).reshape(-1) * PERCENT
        neutral = self.still.estimate(generic_offsets).reshape(POINTS, 3) / PERCENT
        return CanonicalFrame(self.generic.neutral + neutral)

    def _check_capture_reading(self, mirrored: bool) -> None:
        """Warn once when the captured neutral was read otherwise than the faces now measured against it."""
        if self._captured_mirrored is None or self._captured_mirrored == mirrored or self._warned_reading:
            return
        self._warned_reading = True
        log.warning("%s: calibration '%s' was captured from landmarks read %s mirror averaging, these are read "
                    "%s it: capture the neutral again with this graph", self.label, self.config.calibration,
                    "with" if self._captured_mirrored else "without", "with" if mirrored else "without")

    def _observe(self, track_id: int, aligned: np.ndarray, look: np.ndarray | None = None) -> None:
        """Feed a capture in progress, or the track's running estimate."""
        if self.capturing is not None:
            self.capturing.append(aligned)
            if look is not None:
                self.capturing_looks.append(look)
            if len(self.capturing) >= self.config.frames:
                self._finish_capture()
            return
        if look is not None:
            if track_id not in self.look_estimates and len(self.look_estimates) >= MAX_TRACKS:
                self.look_estimates.pop(next(iter(self.look_estimates)))
            self.look_estimates.setdefault(track_id, NeutralEstimate()).add(look)
        if track_id not in self.estimates:
            if len(self.estimates) >= MAX_TRACKS:
                self.estimates.pop(next(iter(self.estimates)))
            self.estimates[track_id] = (NeutralEstimate(), None)
        estimate, frame = self.estimates[track_id]
        if estimate.add(aligned):
            if frame is None:
                log.info("%s: neutral reference: estimated from %d faces (track %d)", self.label, estimate.count,
                         track_id)
            self.estimates[track_id] = (estimate, CanonicalFrame(estimate.current()))

    def _finish_capture(self) -> None:
        neutral = np.median(np.stack(self.capturing), axis=0)
        self.capturing = None
        self.captures += 1
        self._warned_reading = False
        self.fixed = ("captured", CanonicalFrame(neutral))
        values = neutral.reshape(-1)
        stream = "Landmarks[mediapipe.478] aligned to the generic face"
        names = OFFSET_NAMES
        if self.capturing_looks:
            self.fixed_look = np.median(np.stack(self.capturing_looks), axis=0).astype(np.float32)
            values = np.concatenate([values, self.fixed_look])
            names, stream = OFFSET_NAMES + self.look_names, stream + ", and its appearance"
        self.capturing_looks = []
        flat = tuple(float(v) for v in values)
        calibration = store.Calibration(self.config.calibration, names, flat, flat, self.config.frames,
                                        stream + MIRRORED_STREAM if self._captured_mirrored else stream)
        try:
            path = store.save(calibration, self.folder)
            log.info("%s: neutral reference: captured, saved to %s", self.label, path)
        except OSError as exc:
            log.error("%s: neutral captured but not saved to %s: %s", self.label, self.folder, exc)

    def close(self) -> None:
        if self.trigger is not None:
            self.trigger.close()


def neutral_readings(path: str, model: str = "") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(read once, mirror-averaged, the image): the (478, 3) pixel landmarks of the face in an image file, in
    IMAGE mode, both ways the face mesh node reads; one image read and one set of models. ValueError when
    unreadable or faceless."""
    from facegraph.plugins.sources.image import read_image

    from facegraph.plugins.face.mediapipe import mirror_pairs as pairing
    from facegraph.plugins.face.mediapipe.facemesh import FaceMesh
    from facegraph.plugins.face.mediapipe.pipeline import FaceLandmarker

    image = read_image(path) if path else None
    if image is None:
        raise ValueError(f"cannot read an image from {path!r}")
    h, w = image.shape[:2]
    landmarker = FaceLandmarker(model, threads=1, tracking=False, blendshapes=False, pose=False)

    def reading() -> np.ndarray:
        faces = landmarker.process(image)
        if not faces:
            raise ValueError(f"{path}: no face found in the neutral image")
        return faces[0].landmarks * np.array([w, h, w], np.float32)

    once = reading()
    # the same landmark model, now also reading the flipped crop (in turn: one thread here)
    landmarker.tracker.mesh = FaceMesh(landmarker.tracker.mesh.model, pairing.mirror_index(model))
    return once, reading(), image
