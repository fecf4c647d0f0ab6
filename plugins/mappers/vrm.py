"""mapper.vrm: the 52 ARKit/MediaPipe scores as VRM preset expressions (VRM 0.x or 1.0 names).

For avatars without perfect-sync ARKit shapes. With s = mean(mouthSmileLeft, mouthSmileRight),
q = mean(eyeSquintLeft, eyeSquintRight), clip = clamp to [0, 1]:

    Blink   = min(eyeBlinkLeft, eyeBlinkRight)       (both eyes; VRM 1.0: blink)
    Blink_L = eyeBlinkLeft - Blink                   (the rest of one eye; blinkLeft)
    Blink_R = eyeBlinkRight - Blink                  (blinkRight)
    A  = clip(jawOpen - mouthFunnel - mouthPucker)   (aa)
    I  = clip(mean(mouthStretchLeft, Right) + s/2 - jawOpen/2)   (ih)
    U  = clip(mouthPucker - mouthFunnel/2)           (ou)
    E  = clip(min(jawOpen, mean(mouthStretchLeft, Right) + s) * 2 - A)   (ee)
    O  = clip(min(mouthFunnel, jawOpen) * 2)         (oh)
    Fun   = clip(min(s, q))                          (relaxed: a smile with narrowed eyes)
    Joy   = clip(s - Fun)                            (happy: the rest of the smile)
    Angry = clip(mean(browDownLeft, browDownRight) * (1 - s))
    Sorrow = clip(mean(mouthFrownLeft, mouthFrownRight) + browInnerUp/2 - s)   (sad)
    surprised (1.0 only) = clip(mean(eyeWideLeft, eyeWideRight, browInnerUp, jawOpen/2) * 1.5)

Blink and Blink_L add up to eyeBlinkLeft, so a receiver applying both never over-closes an
eye; Joy + Fun = s likewise. Names match the scores case-insensitively; left is the subject's.
"""

from __future__ import annotations

import numpy as np

from facegraph.engine import Field, Schema
from facegraph.values.face import FaceExpression

from facegraph.plugins.mappers.base import Mapper

VRM0 = ("Blink", "Blink_L", "Blink_R", "A", "I", "U", "E", "O", "Joy", "Angry", "Sorrow", "Fun")
VRM1 = ("blink", "blinkLeft", "blinkRight", "aa", "ih", "ou", "ee", "oh", "happy", "angry", "sad", "relaxed",
        "surprised")
PRESETS = {"vrm0": VRM0, "vrm1": VRM1}
INPUTS = ("eyeBlinkLeft", "eyeBlinkRight", "jawOpen", "mouthFunnel", "mouthPucker", "mouthStretchLeft",
          "mouthStretchRight", "mouthSmileLeft", "mouthSmileRight", "eyeSquintLeft", "eyeSquintRight",
          "browDownLeft", "browDownRight", "mouthFrownLeft", "mouthFrownRight", "browInnerUp", "eyeWideLeft",
          "eyeWideRight")


def vrm_expressions(scores: dict[str, float]) -> dict[str, float]:
    """The VRM 1.0 expressions of ARKit scores {name: value} (the formulas of the module docstring)."""
    g = {k: float(scores[k]) for k in INPUTS}

    def clip(x: float) -> float:
        return min(1.0, max(0.0, x))

    smile = (g["mouthSmileLeft"] + g["mouthSmileRight"]) / 2
    squint = (g["eyeSquintLeft"] + g["eyeSquintRight"]) / 2
    stretch = (g["mouthStretchLeft"] + g["mouthStretchRight"]) / 2
    jaw = g["jawOpen"]
    blink = min(g["eyeBlinkLeft"], g["eyeBlinkRight"])
    aa = clip(jaw - g["mouthFunnel"] - g["mouthPucker"])
    relaxed = clip(min(smile, squint))
    return {
        "blink": clip(blink), "blinkLeft": clip(g["eyeBlinkLeft"] - blink), "blinkRight": clip(g["eyeBlinkRight"] - blink),
        "aa": aa, "ih": clip(stretch + smile / 2 - jaw / 2), "ou": clip(g["mouthPucker"] - g["mouthFunnel"] / 2),
        "ee": clip(min(jaw, stretch + smile) * 2 - aa), "oh": clip(min(g["mouthFunnel"], jaw) * 2),
        "happy": clip(smile - relaxed), "angry": clip((g["browDownLeft"] + g["browDownRight"]) / 2 * (1 - smile)),
        "sad": clip((g["mouthFrownLeft"] + g["mouthFrownRight"]) / 2 + g["browInnerUp"] / 2 - smile),
        "relaxed": relaxed,
        "surprised": clip((g["eyeWideLeft"] + g["eyeWideRight"] + g["browInnerUp"] + jaw / 2) / 4 * 1.5),
    }


class VrmMapper(Mapper):
    """ARKit-style scores -> VRM preset expressions: `preset` vrm0 (Blink, A, Joy, ...) or vrm1 (blink, aa, happy, ...).

    Needs an expression with the 52 scores (regressor.blendshapes, or regressor.geometry with
    scores); a missing score is a counted error naming it. Formulas: the module docstring.
    """

    type_name = "mapper.vrm"
    config_schema = Mapper.config_schema | Schema(
        preset=Field(str, "vrm1", "vrm0 (VRM 0.x preset names) or vrm1 (VRM 1.0 expression names)",
                     choices=tuple(PRESETS)))

    def open(self, ctx):
        super().open(ctx)
        self.names = PRESETS[self.config.preset]
        self._lookup: tuple[tuple[str, ...], dict[str, int]] | None = None

    def map_face(self, face: FaceExpression) -> np.ndarray:
        if self._lookup is None or self._lookup[0] != face.names:
            position = {n.lower(): i for i, n in enumerate(face.names)}
            missing = [n for n in INPUTS if n.lower() not in position]
            if missing:
                raise ValueError(f"mapper.vrm: the expression lacks score '{missing[0]}' "
                                 f"({len(missing)} of {len(INPUTS)} missing); expected the 52 ARKit scores")
            self._lookup = (face.names, {n: position[n.lower()] for n in INPUTS})
        values = face.values
        out = vrm_expressions({n: values[i] for n, i in self._lookup[1].items()})
        ordered = [out[n] for n in VRM1]
        return np.asarray(ordered if self.config.preset == "vrm1" else ordered[:12], np.float32)
