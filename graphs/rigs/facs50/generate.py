"""Generate the facs50 sample rig: MediaPipe's canonical face + eyes + mouth cavity, 46 FACS AUs + 4 gaze.

    .venv/bin/python graphs/rigs/facs50/generate.py [--task face_landmarker.task]

Writes facs50.gltf + facs50.bin (mesh, vertex colours, 50 morph targets) and rig.yaml next
to this script, and an ARKit-named variant (arkit52.gltf/.bin/.yaml, 51 shapes, no tongue). The face is the canonical mesh from the MediaPipe model bundle's geometry
metadata (468 vertices, cm, x = subject's left, y up, z toward the viewer); vertex i < 468 is
MediaPipe landmark i, which rig.yaml records. The project adds: the eye and mouth openings
cut out, eyeballs (dark iris on light sclera) behind them, a dark mouth cavity that follows
the lips, lips/brows/lash-line colours, and every shape authored procedurally below.
Shapes act on the subject's side: `_L` moves the subject's left (+x, image right).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import yaml

from facegraph.plugins.rigs.authoring import (MeshBuilder, cavity, eyeball, gaussian, inside_polygon,
                                              interpolate_contour_y, rotate, smoothstep)
from facegraph.plugins.rigs.gltf import MorphMesh, write_gltf

HERE = Path(__file__).resolve().parent

# MediaPipe face-mesh contours (the subject's right eye is R, at negative x).
UPPER_OUTER = [61, 185, 40, 39, 37, 0, 267, 269, 270, 409, 291]
LOWER_OUTER = [61, 146, 91, 181, 84, 17, 314, 405, 321, 375, 291]
UPPER_INNER = [78, 191, 80, 81, 82, 13, 312, 311, 310, 415, 308]
LOWER_INNER = [78, 95, 88, 178, 87, 14, 317, 402, 318, 324, 308]
EYE = {
    "R": dict(upper0=[33, 246, 161, 160, 159, 158, 157, 173, 133], lower0=[33, 7, 163, 144, 145, 153, 154, 155, 133],
              upper1=[247, 30, 29, 27, 28, 56, 190], lower1=[130, 25, 110, 24, 23, 22, 26, 112, 243],
              upper2=[113, 225, 224, 223, 222, 221, 189], lower2=[226, 31, 228, 229, 230, 231, 232, 233, 244],
              brow_upper=[156, 70, 63, 105, 66, 107, 55, 193], brow_lower=[35, 124, 46, 53, 52, 65]),
    "L": dict(upper0=[263, 466, 388, 387, 386, 385, 384, 398, 362], lower0=[263, 249, 390, 373, 374, 380, 381, 382, 362],
              upper1=[467, 260, 259, 257, 258, 286, 414], lower1=[359, 255, 339, 254, 253, 252, 256, 341, 463],
              upper2=[342, 445, 444, 443, 442, 441, 413], lower2=[446, 261, 448, 449, 450, 451, 452, 453, 464],
              brow_upper=[383, 300, 293, 334, 296, 336, 285, 417], brow_lower=[265, 353, 276, 283, 282, 295]),
}
SKIN, LIP, BROW, LASH = (0.86, 0.68, 0.58), (0.72, 0.36, 0.36), (0.36, 0.25, 0.19), (0.30, 0.20, 0.17)
PUPIL, IRIS, SCLERA = (0.03, 0.03, 0.03), (0.27, 0.16, 0.09), (0.93, 0.92, 0.90)
MOUTH_IN, MOUTH_DEEP = (0.30, 0.07, 0.07), (0.06, 0.02, 0.02)
HINGE = (0.0, -0.2, -2.6)   # jaw hinge (temporomandibular joint) line, along x
SIGN = {"L": 1.0, "R": -1.0}


def canonical_mesh(task: str | None) -> tuple[np.ndarray, np.ndarray]:
    """The canonical face (468 x 3 cm, 898 triangles) from the MediaPipe bundle's geometry metadata."""
    from facegraph.plugins.face.mediapipe import bundle
    from facegraph.plugins.face.mediapipe.canonical_face import parse_canonical_face

    face = parse_canonical_face(bundle.member(task or "", bundle.GEOMETRY))
    return face.vertices.astype(np.float64), face.triangles.astype(np.int64)


def edit_neutral(face: np.ndarray) -> np.ndarray:
    """The canonical face reads as squinting with lips apart: open the eyes a little and close the lips."""
    face = face.copy()
    for s in "LR":
        e = EYE[s]
        face[e["upper0"][1:-1], 1] += 0.14
        face[e["upper1"], 1] += 0.07
        face[e["lower0"][1:-1], 1] -= 0.05
        # The canonical brows sit high (trackers read browInnerUp ~0.4): lower them a little.
        above = smoothstep((face[:, 1] - face[e["upper0"], 1].max() - 0.3) / 1.0)
        near = np.exp(-((face[:, 0] - face[e["brow_upper"][4], 0]) ** 2 + (face[:, 1] - face[e["brow_upper"][4], 1]) ** 2) / 4.0)
        face[:, 1] -= 0.3 * above * near
    upper, lower = UPPER_INNER[1:-1], LOWER_INNER[1:-1]
    gap_u = face[upper, 1] - interpolate_contour_y(face[LOWER_INNER], face[upper, 0])
    gap_l = interpolate_contour_y(face[UPPER_INNER], face[lower, 0]) - face[lower, 1]
    face[upper, 1] -= 0.45 * gap_u
    face[lower, 1] += 0.45 * gap_l
    return face


def build_mesh(face: np.ndarray, face_tris: np.ndarray):
    """Face with eye and mouth openings cut, eyeballs and a mouth cavity; returns parts and metadata."""
    n = len(face)
    cut = set()
    for ids in [UPPER_INNER + LOWER_INNER] + [EYE[s]["upper0"] + EYE[s]["lower0"] for s in "LR"]:
        cut.update(i for i, t in enumerate(face_tris) if set(t) <= set(ids))
    tris = np.array([t for i, t in enumerate(face_tris) if i not in cut])
    colors = np.tile(SKIN, (n, 1))
    outer = np.array(UPPER_OUTER + LOWER_OUTER[::-1][1:-1])
    colors[inside_polygon(face[:, :2], face[outer, :2], margin=0.02)] = LIP
    for s in "LR":
        e = EYE[s]
        brow = inside_polygon(face[:, :2], face[e["brow_upper"] + e["brow_lower"][::-1], :2], margin=0.05)
        colors[brow] = BROW
        colors[e["upper0"]] = LASH
    builder = MeshBuilder()
    builder.add(face, tris, colors)
    eyes = {}
    for s in "LR":
        contour = face[EYE[s]["upper0"] + EYE[s]["lower0"][1:-1]]
        width = np.linalg.norm(face[EYE[s]["upper0"][0]] - face[EYE[s]["upper0"][-1]])
        radius = 0.56 * width
        centre = contour.mean(0)
        centre[1] = (face[EYE[s]["upper0"][4], 1] + face[EYE[s]["lower0"][4], 1]) / 2 + 0.05
        front = face[EYE[s]["upper0"][3:6], 2].max() - 0.12   # just behind the lids
        centre[2] = front - radius
        angles = [0.10, 0.17, 0.20, 0.30, 0.39, 0.43, 0.55, 0.75, 1.0, 1.3, 1.65, 2.0]
        ring_cols = [PUPIL, PUPIL, IRIS, IRIS, IRIS, SCLERA] + [SCLERA] * 6
        v, t, c = eyeball(centre, radius, angles, ring_cols)
        ids = builder.add(v, t, c)
        eyes[s] = dict(ids=ids, centre=centre, radius=radius, iris_angle=0.39)
    loop_ids = UPPER_INNER + LOWER_INNER[::-1][1:-1]
    v, t, c, ring = cavity(face[loop_ids], depths=[0.05, 0.9, 2.0], shrink=[1.0, 0.9, 0.55],
                           colors=[MOUTH_IN, MOUTH_IN, MOUTH_DEEP])
    parents = np.array([loop_ids[i % len(loop_ids)] if r < 3 else -1 for i, r in enumerate(ring)])
    builder.add(v, t, c, parents)
    return builder, eyes, parents


def jaw_weights(face: np.ndarray) -> np.ndarray:
    """How much each face vertex follows the jaw: 1 on the lower lip and chin, 0 on the upper lip and above."""
    x, y = np.abs(face[:, 0]), face[:, 1]
    upper = interpolate_contour_y(face[UPPER_INNER], face[:, 0])
    lower = interpolate_contour_y(face[LOWER_INNER], face[:, 0])
    corner_x = abs(face[61, 0])
    mid = np.where(x <= corner_x, (upper + lower) / 2, face[61, 1])
    # Beyond the mouth corners the jaw line rises toward the hinge; the band widens with it.
    line = mid + np.clip(x - corner_x, 0, None) * 0.55
    band = 0.35 + np.clip(x - corner_x, 0, None) * 0.45
    w = smoothstep((line - y) / band + 0.5)
    w[UPPER_OUTER[1:-1] + UPPER_INNER[1:-1]] = 0.0
    w[LOWER_OUTER[1:-1] + LOWER_INNER[1:-1]] = 1.0
    return w


class Shapes:
    """Authoring context: the face vertices, masks and one method per shape family."""

    def __init__(self, face: np.ndarray):
        self.v = face
        self.n = len(face)
        self.jaw = jaw_weights(face)
        x = face[:, 0]
        self.side = {"L": smoothstep(x / 1.2 + 0.5), "R": smoothstep(-x / 1.2 + 0.5)}
        lips = inside_polygon(face[:, :2], face[UPPER_OUTER + LOWER_OUTER[::-1][1:-1], :2], margin=0.35)
        self.lips = lips.astype(float)
        self.upper_lip = self.lips * (1 - self.jaw)
        self.lower_lip = self.lips * self.jaw

    def zero(self) -> np.ndarray:
        return np.zeros((self.n, 3))

    def push(self, weight: np.ndarray, move) -> np.ndarray:
        d = self.zero()
        d[:] = weight[:, None] * np.asarray(move, np.float64)
        return d

    # --- jaw ----------------------------------------------------------------------------
    def jaw_rotation(self, degrees: float) -> np.ndarray:
        opened = rotate(self.v, HINGE, (1, 0, 0), np.radians(degrees) * self.jaw)
        return opened - self.v

    # --- eyes -----------------------------------------------------------------------------
    def lid_close(self, s: str, amount: float = 1.0) -> np.ndarray:
        """Upper lid down onto the lower lid (AU43); the rings above follow less."""
        e, d = EYE[s], self.zero()
        lower_y = interpolate_contour_y(self.v[e["lower0"]], self.v[:, 0])
        for ids, k in ((e["upper0"][1:-1], 1.0), (e["upper1"], 0.55), (e["upper2"], 0.25)):
            d[ids, 1] = (lower_y[ids] - self.v[ids, 1] + 0.02) * k * amount
        d[e["upper0"][1:-1], 2] += 0.15 * amount   # the lid slides over the eyeball
        return d

    def lid_move(self, s: str, ring: str, dy: float, falloff=(1.0, 0.6, 0.3)) -> np.ndarray:
        e, d = EYE[s], self.zero()
        for level, k in zip("012", falloff):
            ids = e[f"{ring}{level}"]
            ids = ids[1:-1] if level == "0" else ids
            d[ids, 1] += dy * k
        return d

    def brow(self, s: str, centre_id: int, radius: float, move) -> np.ndarray:
        above_eye = smoothstep((self.v[:, 1] - self.v[EYE[s]["upper0"], 1].max() - 0.1) / 0.8)
        return self.push(gaussian(self.v, self.v[centre_id], radius, (0, 1)) * above_eye * self.side[s], move)

    # --- mouth ----------------------------------------------------------------------------
    def corner(self, s: str, radius: float, move) -> np.ndarray:
        corner = 291 if s == "L" else 61
        move = np.array(move, np.float64) * (SIGN[s], 1, 1)
        return self.push(gaussian(self.v, self.v[corner], radius, (0, 1)), move)

    def region(self, centre, radius: float, move, mask=None, s: str | None = None) -> np.ndarray:
        w = gaussian(self.v, centre, radius, (0, 1))
        if mask is not None:
            w = w * mask
        if s is not None:
            w = w * self.side[s]
            move = np.array(move, np.float64) * (SIGN[s], 1, 1)
        return self.push(w, move)

    def squash(self, k_upper: float, k_lower: float) -> np.ndarray:
        """Pull each lip's vertices toward the line where the lips meet (thin, pressed or rolled-in lips)."""
        line = interpolate_contour_y(self.v[UPPER_INNER], self.v[:, 0])
        d = self.zero()
        d[:, 1] = -(self.v[:, 1] - line) * (k_upper * self.upper_lip + k_lower * self.lower_lip)
        return d

    def toward_centre(self, mask: np.ndarray, amount: float) -> np.ndarray:
        """Move masked vertices toward the mouth's vertical centre line (pucker, funnel)."""
        d = self.zero()
        d[:, 0] = -self.v[:, 0] * amount * mask
        return d


def author(face: np.ndarray) -> list[tuple[dict, np.ndarray]]:
    """The 46 FACS action-unit shapes and 4 gaze shapes (gaze added by the caller), with metadata."""
    S = Shapes(face)
    v = face
    shapes: list[tuple[dict, np.ndarray]] = []

    def add(name, au, side, region, arkit, delta, doc):
        shapes.append((dict(name=name, au=au, side=side, region=region, arkit=arkit, doc=doc), delta))

    for s in "LR":
        side, e = s, EYE[s]
        inner, mid, outer = e["brow_upper"][5 if s == "R" else 5], e["brow_upper"][3], e["brow_upper"][1]
        add(f"AU1_{s}", 1, side, "brow", ["browInnerUp"],
            S.brow(s, inner, 1.2, (0, 0.9, 0)) + S.brow(s, mid, 1.0, (0, 0.25, 0)), "inner brow raiser")
        add(f"AU2_{s}", 2, side, "brow", [f"browOuterUp{'Left' if s == 'L' else 'Right'}"],
            S.brow(s, outer, 1.5, (0, 0.9, 0)), "outer brow raiser")
        add(f"AU4_{s}", 4, side, "brow", [f"browDown{'Left' if s == 'L' else 'Right'}"],
            S.brow(s, mid, 1.8, (-SIGN[s] * 0.6, -1.1, 0.15)) + S.brow(s, inner, 1.1, (-SIGN[s] * 0.4, -0.6, 0))
            + S.lid_move(s, "upper", -0.15), "brow lowerer")
    for s in "LR":
        word = "Left" if s == "L" else "Right"
        add(f"AU5_{s}", 5, s, "eye", [f"eyeWide{word}"], S.lid_move(s, "upper", 0.45) + S.lid_move(s, "lower", -0.1),
            "upper lid raiser")
        add(f"AU6_{s}", 6, s, "cheek", [f"cheekSquint{word}", f"eyeSquint{word}"],
            S.region(v[EYE[s]["lower2"][4]] + (0, -1.0, 0), 1.8, (0, 0.45, 0.15), s=s)
            + S.lid_move(s, "lower", 0.18, (1.0, 0.8, 0.5)), "cheek raiser")
        add(f"AU7_{s}", 7, s, "eye", [f"eyeSquint{word}"],
            S.lid_move(s, "lower", 0.22, (1.0, 0.5, 0.2)) + S.lid_move(s, "upper", -0.08), "lid tightener")
        add(f"AU43_{s}", 43, s, "eye", [f"eyeBlink{word}"], S.lid_close(s), "eyes closed")
    for s in "LR":
        word = "Left" if s == "L" else "Right"
        nose_wing = 358 if s == "L" else 129
        add(f"AU9_{s}", 9, s, "nose", [f"noseSneer{word}"],
            S.region(v[nose_wing] + (0, 0.6, 0), 1.1, (0.15, 0.7, 0.1), s=s)
            + S.brow(s, EYE[s]["brow_upper"][5], 1.3, (0, -0.6, 0)) + S.region(v[0], 1.3, (0, 0.3, 0), S.upper_lip, s)
            + S.lid_move(s, "lower", 0.12, (1.0, 0.8, 0.6)),
            "nose wrinkler")
        add(f"AU10_{s}", 10, s, "mouth", [f"mouthUpperUp{word}"],
            S.region(v[40 if s == "R" else 270], 1.3, (0, 0.8, 0.05), S.upper_lip, s), "upper lip raiser")
        add(f"AU12_{s}", 12, s, "mouth", [f"mouthSmile{word}"],
            S.corner(s, 1.3, (0.55, 0.7, -0.25)) + S.region(v[205 if s == "R" else 425], 1.5, (0, 0.25, 0.1), s=s),
            "lip corner puller")
        add(f"AU13_{s}", 13, s, "mouth", [f"mouthSmile{word}", "cheekPuff"],
            S.corner(s, 0.9, (0.1, 0.6, 0.1)) + S.region(v[205 if s == "R" else 425], 1.6, (0.2, 0.1, 0.4), s=s),
            "sharp lip puller (cheek puffer)")
        add(f"AU14_{s}", 14, s, "mouth", [f"mouthDimple{word}"], S.corner(s, 0.8, (0.5, 0.05, -0.7)) + S.squash(0.2, 0.2) * S.side[s][:, None],
            "dimpler")
        add(f"AU15_{s}", 15, s, "mouth", [f"mouthFrown{word}"], S.corner(s, 0.9, (0.1, -1.0, 0))
            + S.region(v[91 if s == "R" else 321], 0.8, (0, -0.3, 0), S.lower_lip, s),
            "lip corner depressor")
        add(f"AU16_{s}", 16, s, "mouth", [f"mouthLowerDown{word}"],
            S.region(v[181 if s == "R" else 405], 1.3, (0.05, -0.9, 0.15), S.lower_lip, s), "lower lip depressor")
        add(f"AU20_{s}", 20, s, "mouth", [f"mouthStretch{word}"], S.corner(s, 1.5, (0.75, -0.2, -0.15)),
            "lip stretcher")
        add(f"AU30_{s}", 30, s, "jaw", [f"jaw{word}"], S.push(S.jaw, (SIGN[s] * 2.0, 0, 0)), "jaw sideways")
    gap = S.zero()
    gap[UPPER_INNER[1:-1], 1] = -(v[UPPER_INNER[1:-1], 1] - interpolate_contour_y(v[LOWER_INNER], v[UPPER_INNER[1:-1], 0])) / 2
    gap[LOWER_INNER[1:-1], 1] = (interpolate_contour_y(v[UPPER_INNER], v[LOWER_INNER[1:-1], 0]) - v[LOWER_INNER[1:-1], 1]) / 2
    thin = S.squash(0.45, 0.45)
    add("AU8", 8, "C", "mouth", ["mouthClose"], gap * 0.9, "lips toward each other")
    add("AU17", 17, "C", "chin", ["mouthShrugLower"],
        S.region(v[199], 1.8, (0, 0.8, 0.4), S.jaw) + S.region(v[17], 1.3, (0, 0.5, 0.5), S.lower_lip),
        "chin raiser")
    add("AU18", 18, "C", "mouth", ["mouthPucker"], S.toward_centre(S.lips, 0.38) + S.push(S.lips, (0, 0, 0.6)) + gap * 0.6,
        "lip pucker")
    funnel = S.zero()
    funnel[UPPER_INNER[1:-1], 1] = 0.55
    funnel[LOWER_INNER[1:-1], 1] = -0.75
    add("AU22", 22, "C", "mouth", ["mouthFunnel"], S.toward_centre(S.lips, 0.3) + S.push(S.lips, (0, 0, 0.6)) + funnel,
        "lip funneler")
    add("AU23", 23, "C", "mouth", ["mouthPressLeft", "mouthPressRight"], thin + S.toward_centre(S.lips, 0.08),
        "lip tightener")
    add("AU24", 24, "C", "mouth", ["mouthPressLeft", "mouthPressRight", "mouthClose"], gap + thin * 0.7,
        "lip pressor")
    part = S.zero()
    part[UPPER_INNER[1:-1] + UPPER_OUTER[1:-1], 1] = 0.15
    part += S.push(S.lower_lip, (0, -0.45, 0))
    add("AU25", 25, "C", "mouth", ["jawOpen", "mouthLowerDownLeft", "mouthLowerDownRight"], part, "lips part")
    add("AU26", 26, "C", "jaw", ["jawOpen"], S.jaw_rotation(12), "jaw drop")
    add("AU27", 27, "C", "jaw", ["jawOpen", "mouthStretchLeft", "mouthStretchRight"],
        S.jaw_rotation(24) + S.toward_centre(S.lips, 0.1),
        "mouth stretch")
    roll = S.squash(0.85, 0.85) + S.push(S.lips, (0, 0, -0.5))
    add("AU28", 28, "C", "mouth", ["mouthRollUpper", "mouthRollLower"], roll + gap * 0.8, "lip suck")
    add("AU29", 29, "C", "jaw", ["jawForward"], S.push(S.jaw, (0, -0.25, 1.0)), "jaw thrust")
    cheeks = sum(S.region(v[c] + (SIGN[s] * 0.6, -2.4, 0), 2.0, (1.3, 0, 0.6), s=s) for s, c in (("L", 425), ("R", 205)))
    add("AU33", 33, "C", "cheek", ["cheekPuff"], cheeks + gap * 0.5 + S.push(S.lips, (0, 0, 0.4)) + S.squash(0.3, 0.3),
        "cheek blow")
    add("AU35", 35, "C", "cheek", ["mouthPucker"], -0.8 * cheeks + S.toward_centre(S.lips, 0.12), "cheek suck")
    nostrils = sum(S.region(v[c], 0.7, (0.35, 0.05, 0), s=s) for s, c in (("L", 327), ("R", 98)))
    add("AU38", 38, "C", "nose", ["noseSneerLeft", "noseSneerRight"], nostrils, "nostril dilator")
    return shapes


def gaze_deltas(vertices: np.ndarray, eyes: dict) -> list[tuple[dict, np.ndarray]]:
    """Both eyeballs rotated: gaze to the subject's left/right (25 deg), up/down (28 deg)."""
    out = []
    specs = [("gazeLeft", (0, 1, 0), 25, ["eyeLookOutLeft", "eyeLookInRight"]),
             ("gazeRight", (0, 1, 0), -25, ["eyeLookInLeft", "eyeLookOutRight"]),
             ("gazeUp", (1, 0, 0), -28, ["eyeLookUpLeft", "eyeLookUpRight"]),
             ("gazeDown", (1, 0, 0), 28, ["eyeLookDownLeft", "eyeLookDownRight"])]
    for name, axis, degrees, arkit in specs:
        d = np.zeros_like(vertices)
        for eye in eyes.values():
            ids = eye["ids"]
            d[ids] = rotate(vertices[ids], eye["centre"], axis, np.radians(degrees)) - vertices[ids]
        out.append((dict(name=name, side="C", region="gaze", arkit=arkit, doc=f"eyes rotate {degrees:+d} deg"), d))
    return out


def arkit_shapes(face: np.ndarray, eyes: dict, au: dict[str, np.ndarray], expand) -> list[tuple[dict, np.ndarray]]:
    """The ARKit-52 variant (tongueOut left out: the rig has no tongue): mostly the AU shapes under
    ARKit names, plus per-eye gaze, a sideways mouth shift and separate lip rolls."""
    S = Shapes(face)
    out = []
    mouth = gaussian(face, (face[13] + face[14]) / 2, 2.0, (0, 1))

    def add(name, delta):
        out.append((dict(name=name, arkit=[name]), delta))

    for s, word in (("L", "Left"), ("R", "Right")):
        add(f"browDown{word}", au[f"AU4_{s}"])
        add(f"browOuterUp{word}", au[f"AU2_{s}"])
        add(f"cheekSquint{word}", au[f"AU6_{s}"])
        add(f"eyeBlink{word}", au[f"AU43_{s}"])
        add(f"eyeSquint{word}", au[f"AU7_{s}"])
        add(f"eyeWide{word}", au[f"AU5_{s}"])
        eye = eyes[s]
        inward = -SIGN[s]   # toward the nose
        for look, axis, degrees in (("Down", (1, 0, 0), 28), ("Up", (1, 0, 0), -28),
                                    ("In", (0, 1, 0), 25 * inward), ("Out", (0, 1, 0), -25 * inward)):
            d = np.zeros((len(au["AU1_L"]), 3))
            d[eye["ids"]] = rotate(eye["vertices"], eye["centre"], axis, np.radians(degrees)) - eye["vertices"]
            add(f"eyeLook{look}{word}", d)
        add(f"jaw{word}", au[f"AU30_{s}"])
        add(f"mouthDimple{word}", au[f"AU14_{s}"])
        add(f"mouthFrown{word}", au[f"AU15_{s}"])
        add(f"mouthLowerDown{word}", au[f"AU16_{s}"])
        add(f"mouthPress{word}", expand(S.squash(0.45, 0.45) * S.side[s][:, None]))
        add(f"mouthSmile{word}", au[f"AU12_{s}"])
        add(f"mouthStretch{word}", au[f"AU20_{s}"])
        add(f"mouthUpperUp{word}", au[f"AU10_{s}"])
        add(f"noseSneer{word}", au[f"AU9_{s}"])
        add(f"mouth{word}", expand(S.push(mouth, (SIGN[s] * 1.2, 0, 0))))
    add("browInnerUp", au["AU1_L"] + au["AU1_R"])
    add("cheekPuff", au["AU33"])
    add("jawForward", au["AU29"])
    add("jawOpen", expand(S.jaw_rotation(22)))
    add("mouthClose", au["AU8"])
    add("mouthFunnel", au["AU22"])
    add("mouthPucker", au["AU18"])
    add("mouthRollLower", expand(S.squash(0.0, 0.85) + S.push(S.lower_lip, (0, 0, -0.4))))
    add("mouthRollUpper", expand(S.squash(0.85, 0.0) + S.push(S.upper_lip, (0, 0, -0.4))))
    add("mouthShrugLower", au["AU17"])
    add("mouthShrugUpper", expand(S.push(S.upper_lip, (0, 0.3, 0.3))))
    order = {n: i for i, n in enumerate(ARKIT_ORDER)}
    return sorted(out, key=lambda item: order[item[0]["name"]])


ARKIT_ORDER = (
    "browDownLeft", "browDownRight", "browInnerUp", "browOuterUpLeft", "browOuterUpRight", "cheekPuff",
    "cheekSquintLeft", "cheekSquintRight", "eyeBlinkLeft", "eyeBlinkRight", "eyeLookDownLeft", "eyeLookDownRight",
    "eyeLookInLeft", "eyeLookInRight", "eyeLookOutLeft", "eyeLookOutRight", "eyeLookUpLeft", "eyeLookUpRight",
    "eyeSquintLeft", "eyeSquintRight", "eyeWideLeft", "eyeWideRight", "jawForward", "jawLeft", "jawOpen", "jawRight",
    "mouthClose", "mouthDimpleLeft", "mouthDimpleRight", "mouthFrownLeft", "mouthFrownRight", "mouthFunnel",
    "mouthLeft", "mouthLowerDownLeft", "mouthLowerDownRight", "mouthPressLeft", "mouthPressRight", "mouthPucker",
    "mouthRight", "mouthRollLower", "mouthRollUpper", "mouthShrugLower", "mouthShrugUpper", "mouthSmileLeft",
    "mouthSmileRight", "mouthStretchLeft", "mouthStretchRight", "mouthUpperUpLeft", "mouthUpperUpRight",
    "noseSneerLeft", "noseSneerRight")

ARKIT_RULES = [
    ["mouthLeft", "mouthRight"], ["jawLeft", "jawRight"], ["mouthSmileLeft", "mouthFrownLeft"],
    ["mouthSmileRight", "mouthFrownRight"], ["eyeLookInLeft", "eyeLookOutLeft"], ["eyeLookInRight", "eyeLookOutRight"],
    ["eyeLookUpLeft", "eyeLookDownLeft"], ["eyeLookUpRight", "eyeLookDownRight"], ["eyeLookInLeft", "eyeLookInRight"],
    ["eyeLookOutLeft", "eyeLookOutRight"], ["mouthPucker", "mouthStretchLeft"], ["mouthPucker", "mouthStretchRight"],
    ["mouthPressLeft", "jawOpen"], ["mouthPressRight", "jawOpen"], ["mouthFunnel", "mouthPressLeft"],
    ["mouthFunnel", "mouthPressRight"], ["browDownLeft", "browOuterUpLeft"], ["browDownRight", "browOuterUpRight"],
    ["eyeWideLeft", "eyeBlinkLeft"], ["eyeWideRight", "eyeBlinkRight"], ["cheekPuff", "jawOpen"],
]


RULES = [
    ["AU12_L", "AU15_L"], ["AU12_R", "AU15_R"], ["AU13_L", "AU15_L"], ["AU13_R", "AU15_R"],
    ["AU30_L", "AU30_R"], ["AU18", "AU20_L"], ["AU18", "AU20_R"], ["AU22", "AU20_L"], ["AU22", "AU20_R"],
    ["AU24", "AU25"], ["AU24", "AU26"], ["AU24", "AU27"], ["AU8", "AU25"], ["AU8", "AU26"], ["AU8", "AU27"],
    ["AU23", "AU22"], ["AU24", "AU22"], ["AU28", "AU22"], ["AU28", "AU18"], ["AU28", "AU25"],
    ["AU26", "AU27"], ["AU33", "AU35"], ["AU33", "AU25"], ["AU33", "AU26"], ["AU33", "AU27"],
    ["AU2_L", "AU4_L"], ["AU2_R", "AU4_R"], ["AU5_L", "AU43_L"], ["AU5_R", "AU43_R"], ["AU5_L", "AU7_L"],
    ["AU5_R", "AU7_R"], ["gazeLeft", "gazeRight"], ["gazeUp", "gazeDown"],
]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", help="face_landmarker.task bundle (default: the model store's copy)")
    parser.add_argument("--out", default=str(HERE), help="output folder (default: next to this script)")
    args = parser.parse_args(argv)
    face, face_tris = canonical_mesh(args.task)
    face = edit_neutral(face)
    builder, eyes, parents = build_mesh(face, face_tris)
    vertices, triangles, colors, parents = builder.build()
    shapes = author(face) + gaze_deltas(vertices, eyes)
    assert len(shapes) == 50, len(shapes)
    followers = np.flatnonzero(parents >= 0)

    def expand(delta: np.ndarray) -> np.ndarray:
        """A face-only (468) or full delta -> full mesh; the cavity copies its lip vertex's motion."""
        full = np.zeros_like(vertices)
        full[: len(delta)] = delta
        full[followers] = full[parents[followers]]
        full[np.abs(full) < 1e-4] = 0.0   # Gaussian tails below a micron: zero, so targets store sparse
        return full.astype(np.float32)

    targets = {meta["name"]: expand(delta) for meta, delta in shapes}
    for eye in eyes.values():
        eye["vertices"] = vertices[eye["ids"]]
    arkit = arkit_shapes(face, eyes, targets, expand)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_gltf(out / "facs50.gltf", MorphMesh(vertices.astype(np.float32), triangles.astype(np.int32),
                                              colors.astype(np.float32), targets), name="facs50")
    iris = {}
    for s, eye in eyes.items():
        ids = eye["ids"]   # pole, then 12 rings of 24: the iris edge is ring 5 (index 4)
        edge = ids[1 + 4 * 24: 1 + 5 * 24]
        iris[s] = [int(ids[0])] + [int(edge[k]) for k in (0, 6, 12, 18)]
    rig = {
        "version": 1,
        "name": "facs50",
        "doc": "Project-built sample rig: MediaPipe canonical face, 46 FACS action units + 4 gaze shapes. "
               "Generated by generate.py; do not edit by hand.",
        "blendshapes": [{k: m[k] for k in ("name", "au", "side", "region", "arkit", "doc") if m.get(k) is not None}
                        for m, _ in shapes],
        "rules": {"threshold": 0.05, "exclusive": RULES},
        "geometry": {"format": "gltf", "path": "facs50.gltf"},
        "landmarks": {"scheme": "mediapipe478",
                      "doc": "landmark k = vertex k for k < 468; 468-477 = iris centre, then 4 iris-edge vertices "
                             "(+x, +y, -x, -y at rest) of the subject's right eye, then the left eye",
                      "vertices": list(range(468)) + iris["R"] + iris["L"]},
        "maya": {"node": "facs50_blendShape", "mesh": "facs50"},
    }
    header = "# Generated by graphs/rigs/facs50/generate.py -- edit the script, not this file.\n"
    (out / "rig.yaml").write_text(header + yaml.safe_dump(rig, sort_keys=False, width=120, default_flow_style=None),
                                  encoding="utf-8")
    write_gltf(out / "arkit52.gltf", MorphMesh(vertices.astype(np.float32), triangles.astype(np.int32),
                                               colors.astype(np.float32), {m["name"]: d for m, d in arkit}),
               name="arkit52")
    variant = dict(rig, name="arkit52",
                   doc="ARKit-named variant of facs50 (51 shapes; no tongueOut): the same face, shapes built "
                       "from the AU shapes. Generated by generate.py; do not edit by hand.",
                   blendshapes=[m["name"] for m, _ in arkit], rules={"threshold": 0.05, "exclusive": ARKIT_RULES},
                   geometry={"format": "gltf", "path": "arkit52.gltf"},
                   maya={"node": "arkit52_blendShape", "mesh": "arkit52"})
    (out / "arkit52.yaml").write_text(header + yaml.safe_dump(variant, sort_keys=False, width=120,
                                                              default_flow_style=None), encoding="utf-8")
    print(f"wrote {out / 'facs50.gltf'} ({len(vertices)} vertices, {len(triangles)} triangles, "
          f"{len(targets)} shapes), {out / 'rig.yaml'}, and the ARKit variant arkit52.gltf/.yaml ({len(arkit)} shapes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
