"""Generate the ict52 sample rig from the ICT FaceKit data: a scan-based face, 53 ARKit-style shapes.

    .venv/bin/python graphs/rigs/ict52/generate.py [/work/shared/rigs/ict-facekit/ict_facekit.npz]

Reads the converted ICT FaceKit arrays (see that folder's README.md; USC ICT, MIT licence) and
writes next to this script: ict52.gltf + ict52.bin (mesh, vertex colours, 53 sparse morph
targets), rig.yaml and a copy of the data's LICENSE. Deterministic: the same input gives the
same bytes. What the script adds to the data, and why:

- Framing: only what a render of the face needs (frontal, or the head turned up to 20 deg) is
  kept. The skin (face and head/neck parts) is cut along an outline in the frontal projection:
  the jaw contour (Multi-PIE landmarks 0-16) pushed out 0.25 cm at the temples and 1.5 cm under
  the chin (an open jaw still shows skin), closed by a half ellipse 4.6 cm above the brows. The
  cut splits the triangles it crosses (new vertices interpolate position, colour and every
  delta), so the silhouette is smooth. Ears, scalp, neck and the back of the head go, and the
  renderer, which frames the neutral's bounding box, fills the image with the face (forehead to
  chin = 78 % of the height, `render.fill`). Also dropped: the eyeballs' inner "iris" shells
  (hidden under the sclera shells), the sclera shells' back halves, skin behind z = 2.5 cm (ear
  remnants), every triangle facing more than 114 deg away from the camera in the neutral and in
  each shape (still a back face with the head turned 20 deg), and the mouth and eye socket
  triangles that no pose shows (z-buffer test at 384 px: the neutral, each shape at 1 and
  wide-open mouths, each with the head turned up to 20 deg, and 200 training-like samples; 3
  rings of neighbours kept).
  24,591 -> 15,340 vertices, 48,836 -> 28,221 triangles.
- Colours (per vertex on the neutral, so they follow the shapes): skin; lips inside the outer
  lip contour (landmarks 48-59, frontal projection) and outside the inner one (60-67); brows:
  a tapered band along landmarks 17-21 and 22-26; a dark line along the upper lids (36-39,
  42-45); sclera, iris (within 30 deg of the eyeball's forward axis) and pupil (within 13 deg)
  on the sclera shell's front cap; dark eye sockets; a mouth socket, gums/tongue and teeth that
  darken with depth (the renderer has no occlusion; a real mouth is dark inside).
- Gaze: the FaceKit's eyeLook shapes only move the lids (its eyeballs are rotated by the
  application), so this script adds the eyeball rotation to them: in/out 30 deg, up 25 deg,
  down 30 deg about each eyeball's centre, stored as deltas like every other shape.
- Size: a vertex whose delta is below 1e-4 cm in every axis is stored as not moving; targets
  are glTF sparse accessors (uint16 indices + float32 values of the moving vertices only; the
  few shapes that move nearly every vertex, jaw shapes, are dense where that is smaller),
  colours normalized uint8 (write_gltf(..., compact=True)): 3.9 MB instead of 15.6 MB of deltas.
- Rules: FACS exclusion rules (RULES below, each with its reason).

`_L` is the subject's left (+x, image right), as in the data; the ARKit hint of `eyeBlink_L`
is `eyeBlinkLeft`. browInnerUp and cheekPuff are split into _L/_R; both halves hint the one
ARKit coefficient.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

import numpy as np
import yaml

from facegraph.plugins.rigs.gltf import MorphMesh, write_gltf

HERE = Path(__file__).resolve().parent
DEFAULT_DATA = Path("/work/shared/rigs/ict-facekit/ict_facekit.npz")
THRESHOLD = 1e-4          # cm: a vertex moving less than this in every axis is not stored for a shape

SKIN, LIP, BROW, LASH = (0.86, 0.68, 0.58), (0.72, 0.36, 0.36), (0.36, 0.25, 0.19), (0.30, 0.20, 0.17)
PUPIL, IRIS, SCLERA = (0.03, 0.03, 0.03), (0.27, 0.16, 0.09), (0.93, 0.92, 0.90)
EYE_SOCKET = (0.45, 0.24, 0.22)
MOUTH_IN, MOUTH_DEEP = (0.30, 0.07, 0.07), (0.06, 0.02, 0.02)
GUMS, TEETH = (0.55, 0.24, 0.24), (0.90, 0.87, 0.80)
IRIS_DEG, PUPIL_DEG = 30.0, 13.0
BROW_DROP = 0.40          # cm: the brow band's centre line below landmarks 17-26
VISIBLE_SIZE, VISIBLE_SAMPLES, VISIBLE_RINGS = 384, 200, 3   # socket pruning (seen_triangles)
# head turns (yaw, pitch; deg) a socket triangle must stay hidden under to be dropped: beyond the
# +-15 deg of training's random views (plugins/rigs/view.py)
TURNS = [(0, 0), (20, 0), (-20, 0), (0, 20), (0, -20), (15, 15), (-15, 15), (15, -15), (-15, -15)]
SKIN_Z_CUT = 2.5          # cm: skin behind this (ears, the back of the head) is cut off
FACING = -0.4             # a triangle whose normal's z stays below this (> 114 deg from the camera) goes
GAZE_DEG = {"In": 30.0, "Out": 30.0, "Up": 25.0, "Down": 30.0}

# Exclusion rules: [a, b] may not be active together. Three reasons (checked on the data with
# the cosine between the two shapes' deltas, and with the inner-lip gap of the pair at weight 1):
#   opposing: the pair moves the same vertices opposite ways (cosine < -0.6, or named by issue 11):
#     at equal weights the face looks like neither, so a mapper cannot tell the sum from neutral;
#   anatomy: eyes cannot diverge (both out, one up and one down); puffed cheeks need closed lips;
#     pressed lips need a closed jaw;
#   crossing: the pair pushes the upper lip through the lower one (> 0.3 cm more than either alone).
RULES: list[tuple[list[str], str]] = [
    (["jawLeft", "jawRight"], "opposing (cosine -0.97)"),
    (["mouthLeft", "mouthRight"], "opposing (-0.80)"),
]
for _s in "LR":
    _o = "R" if _s == "L" else "L"
    RULES += [
        ([f"mouthSmile_{_s}", f"mouthFrown_{_s}"], "opposing: lip corner up vs down"),
        ([f"eyeBlink_{_s}", f"eyeWide_{_s}"], "opposing (-0.80)"),
        ([f"eyeBlink_{_s}", f"eyeLookUp_{_s}"], "opposing lids (-0.71)"),
        ([f"eyeLookDown_{_s}", f"eyeWide_{_s}"], "opposing upper lid (-0.92 on the lids)"),
        ([f"eyeLookUp_{_s}", f"eyeLookDown_{_s}"], "opposing (-0.93)"),
        ([f"eyeLookIn_{_s}", f"eyeLookOut_{_s}"], "opposing (-0.97)"),
        ([f"eyeLookUp_{_s}", f"eyeLookDown_{_o}"], "anatomy: the eyes cannot diverge vertically"),
        ([f"browDown_{_s}", f"browInnerUp_{_s}"], "opposing: inner brow down vs up"),
        ([f"browDown_{_s}", f"browOuterUp_{_s}"], "opposing (-0.67)"),
        ([f"mouthPress_{_s}", "jawOpen"], "anatomy: pressed lips need a closed jaw"),
        ([f"mouthPress_{_s}", f"mouthLowerDown_{_s}"], "opposing (-0.71)"),
        ([f"mouthPress_{_s}", "mouthShrugLower"], "crossing (lips cross by 0.74 cm)"),
        ([f"mouthPress_{_s}", "mouthRollLower"], "crossing (0.43 cm)"),
        ([f"mouthLowerDown_{_s}", "mouthShrugLower"], "opposing (-0.74)"),
        ([f"mouthLowerDown_{_s}", "mouthClose"], "opposing (-0.74)"),
        ([f"mouthFrown_{_s}", f"noseSneer_{_s}"], "opposing (-0.67)"),
        ([f"cheekPuff_{_s}", "jawOpen"], "anatomy: puffed cheeks need closed lips"),
    ]
RULES += [
    (["eyeLookOut_L", "eyeLookOut_R"], "anatomy: the eyes cannot diverge"),
    (["mouthPucker", "mouthClose"], "named by issue 11: together the lips pass through each other"),
    (["mouthRollLower", "mouthShrugLower"], "crossing (0.99 cm)"),
    (["mouthRollLower", "mouthClose"], "crossing (0.37 cm more than mouthClose alone)"),
    (["mouthShrugLower", "mouthClose"], "crossing (0.69 cm more)"),
]

ARKIT_AU = {   # the usual FACS action unit of each ARKit coefficient (a hint for people, not used in code)
    "browDown": 4, "browInnerUp": 1, "browOuterUp": 2, "cheekPuff": 34, "cheekSquint": 6, "eyeBlink": 43,
    "eyeSquint": 7, "eyeWide": 5, "jawForward": 29, "jawLeft": 30, "jawRight": 30, "jawOpen": 26,
    "mouthDimple": 14, "mouthFrown": 15, "mouthFunnel": 22, "mouthLowerDown": 16, "mouthPress": 24,
    "mouthPucker": 18, "mouthRollLower": 28, "mouthRollUpper": 28, "mouthShrugLower": 17, "mouthSmile": 12,
    "mouthStretch": 20, "mouthUpperUp": 10, "noseSneer": 9,
}


def load(path: Path) -> dict:
    data = np.load(path)
    parts = {str(n): tuple(int(v) for v in r) for n, r in zip(data["part_names"], data["part_ranges"])}
    return dict(names=[str(n) for n in data["names"]], neutral=data["neutral"].astype(np.float64),
                triangles=data["triangles"].astype(np.int64), deltas=data["deltas"].astype(np.float32),
                parts=parts, landmarks=data["landmarks_multipie68"].astype(np.int64))


def part_of(n: int, parts: dict) -> np.ndarray:
    """Part name index per vertex, in the order of `parts`."""
    out = np.full(n, -1)
    for i, (start, end) in enumerate(parts.values()):
        out[start:end] = i
    return out


# --- 2-D geometry in the frontal projection (x, y) --------------------------------------------
def segment_distance(points: np.ndarray, line: np.ndarray, closed: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Distance of each point to a polyline, and the arc-length parameter (0..1) of the nearest point."""
    b = np.roll(line, -1, axis=0) if closed else line[1:]
    a = line[: len(b)]
    seg = b - a
    length = np.linalg.norm(seg, axis=1)
    start = np.concatenate([[0.0], np.cumsum(length)])[:-1]
    rel = points[:, None, :] - a[None]
    t = np.clip((rel * seg[None]).sum(2) / np.maximum(length ** 2, 1e-12)[None], 0, 1)
    dist = np.linalg.norm(rel - t[..., None] * seg[None], axis=2)
    k = dist.argmin(1)
    rows = np.arange(len(points))
    param = (start[k] + t[rows, k] * length[k]) / length.sum()
    return dist[rows, k], param


def inside(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Even-odd test: is each point inside the closed polygon?"""
    a, b = polygon, np.roll(polygon, -1, axis=0)
    x, y = points[:, 0:1], points[:, 1:2]
    crosses = (a[None, :, 1] > y) != (b[None, :, 1] > y)
    xcross = a[None, :, 0] + (y - a[None, :, 1]) * (b[None, :, 0] - a[None, :, 0]) / np.where(
        b[None, :, 1] == a[None, :, 1], 1e-12, b[None, :, 1] - a[None, :, 1])
    return ((crosses & (x < xcross)).sum(1) % 2) == 1


def signed_distance(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Distance to the polygon's outline, positive inside."""
    dist, _ = segment_distance(points, polygon, closed=True)
    return np.where(inside(points, polygon), dist, -dist)


def smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def rotation(axis: str, degrees: float) -> np.ndarray:
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


# --- the rig ------------------------------------------------------------------------------------
def eyeballs(data: dict) -> dict:
    """Per side: sclera vertex ids, the eyeball centre (the sclera shell's bounding-box centre) and
    each vertex's angle (deg) from the eyeball's forward (+z) axis."""
    out = {}
    for side, word in (("L", "left"), ("R", "right")):
        start, end = data["parts"][f"eyeball_{word}_sclera"]
        ids = np.arange(start, end)
        p = data["neutral"][ids]
        centre = (p.min(0) + p.max(0)) / 2
        v = p - centre
        angle = np.degrees(np.arccos(np.clip(v[:, 2] / np.linalg.norm(v, axis=1), -1, 1)))
        out[side] = dict(ids=ids, centre=centre, angle=angle)
    return out


def add_gaze(data: dict, eyes: dict) -> None:
    """Add the eyeball rotation to the eyeLook shapes (in place). Positive angle about +y turns the
    front toward +x; positive about +x turns it down."""
    for i, name in enumerate(data["names"]):
        if not name.startswith("eyeLook"):
            continue
        look, side = name[len("eyeLook"):-2], name[-1]
        sign = 1.0 if side == "L" else -1.0          # the subject's left eye is at +x
        axis, degrees = {"In": ("y", -sign * GAZE_DEG["In"]), "Out": ("y", sign * GAZE_DEG["Out"]),
                         "Up": ("x", -GAZE_DEG["Up"]), "Down": ("x", GAZE_DEG["Down"])}[look]
        eye = eyes[side]
        p = data["neutral"][eye["ids"]] - eye["centre"]
        data["deltas"][i, eye["ids"]] += (p @ rotation(axis, degrees).T - p).astype(np.float32)


def colours(data: dict, eyes: dict) -> np.ndarray:
    v, parts, lm = data["neutral"], data["parts"], data["landmarks"]
    part = part_of(len(v), parts)
    names = list(parts)
    col = np.zeros((len(v), 3))

    def ids(*which):
        return np.flatnonzero(np.isin(part, [names.index(w) for w in which]))

    def paint(where, colour, amount=1.0):
        amount = np.broadcast_to(np.asarray(amount, np.float64), (len(where),))[:, None]
        col[where] = col[where] * (1 - amount) + np.asarray(colour) * amount

    skin = ids("face", "head_neck")
    col[skin] = SKIN
    face = ids("face")
    xy = v[face, :2]
    # Lips: inside the outer contour (soft over 0.1 cm), mouth colour inside the inner contour.
    outer, inner = v[lm[48:60], :2], v[lm[60:68], :2]
    paint(face, LIP, smoothstep(signed_distance(xy, outer) / 0.1 + 0.5))
    paint(face, MOUTH_IN, smoothstep(signed_distance(xy, inner) / 0.04 + 0.5))
    # Brows: a band along each brow's landmarks, 0.85 cm wide at the inner end, 0.5 at the outer,
    # centred BROW_DROP below the landmarks (they sit on the brow's upper edge).
    for start, inner_end_last in ((17, True), (22, False)):
        line = v[lm[start:start + 5], :2] - (0, BROW_DROP)
        dist, t = segment_distance(xy, line)
        t = t if inner_end_last else 1 - t           # t = 1 at the inner (nose) end
        half = 0.25 + 0.175 * t
        paint(face, BROW, smoothstep((half - dist) / 0.12 + 0.5))
    # Lash line: a dark line along each upper lid (landmarks 36-39, 42-45).
    for start in (36, 42):
        dist, _ = segment_distance(xy, v[lm[start:start + 4], :2])
        paint(face, LASH, smoothstep((0.08 - dist) / 0.05 + 0.5))
    col[ids("eye_socket_left", "eye_socket_right")] = EYE_SOCKET
    # Eyes: sclera shell front cap = iris and pupil (the iris shells are dropped: hidden).
    for eye in eyes.values():
        a = eye["angle"]
        col[eye["ids"]] = SCLERA
        paint(eye["ids"], IRIS, smoothstep((IRIS_DEG - a) / 2.0 + 0.5))
        paint(eye["ids"], PUPIL, smoothstep((PUPIL_DEG - a) / 2.0 + 0.5))
    # Mouth: socket, gums/tongue and teeth darken from the lips (z ~ 10.8) to the back (z ~ 6).
    depth = smoothstep((v[:, 2] - 6.0) / 4.5)[:, None]
    socket = ids("mouth_socket")
    col[socket] = np.asarray(MOUTH_DEEP) + (np.asarray(MOUTH_IN) - MOUTH_DEEP) * depth[socket]
    for which, colour in (("gums_tongue", GUMS), ("teeth", TEETH)):
        sel = ids(which)
        col[sel] = np.asarray(colour) * (0.3 + 0.7 * depth[sel])
    return col


def face_outline(data: dict) -> np.ndarray:
    """The skin kept: the jaw contour (landmarks 0-16) pushed out 0.25 cm at the temples, 1.5 cm
    under the chin, closed by a half ellipse over the forehead up to 4.6 cm above the brows."""
    v, lm = data["neutral"], data["landmarks"]
    jaw = v[lm[0:17], :2]
    centre = np.array([0.0, jaw[[0, 16], 1].mean()])
    push = 0.25 + 1.25 * np.sin(np.linspace(0, np.pi, 17)) ** 2
    out = jaw - centre
    out = centre + out * (1 + push / np.linalg.norm(out, axis=1))[:, None]
    top = v[lm[17:27], 1].max() + 4.6
    half_width = (out[16, 0] - out[0, 0]) / 2
    arc = np.linspace(0, np.pi, 25)[1:-1]
    cap = np.stack([centre[0] + half_width * np.cos(arc), centre[1] + (top - centre[1]) * np.sin(arc)], 1)
    return np.concatenate([out, cap])


def clip(v: np.ndarray, t: np.ndarray, f: np.ndarray, attrs: list[np.ndarray]):
    """Cut the mesh along the level set f = 0 (keep f > 0), splitting the triangles it crosses.

    A new vertex on a crossed edge interpolates the position and every per-vertex array in
    `attrs` (colours; deltas as (S, V, 3)) linearly, so it deforms like the surface under it.
    Windings are kept. Returns (vertices, triangles, attrs).
    """
    f = np.where(f >= 0, np.maximum(f, 0.02), np.minimum(f, -0.02))   # no vertex exactly on the cut
    inside = f > 0
    count = inside[t].sum(1)
    kept = [t[count == 3]]
    edges: dict[tuple[int, int], int] = {}
    new_a, new_b, new_w = [], [], []

    def cut(a: int, b: int) -> int:
        key = (min(a, b), max(a, b))
        if key not in edges:
            edges[key] = len(v) + len(new_a)
            new_a.append(a)
            new_b.append(b)
            new_w.append(f[a] / (f[a] - f[b]))
        return edges[key]

    for tri, n in zip(t[(count == 1) | (count == 2)], count[(count == 1) | (count == 2)]):
        odd = int(np.flatnonzero(inside[tri] == (n == 1))[0])   # the one vertex on its own side
        p0, p1, p2 = (int(x) for x in np.roll(tri, -odd))          # a cyclic shift keeps the winding
        if n == 1:
            kept.append([[p0, cut(p0, p1), cut(p0, p2)]])
        else:
            e01, e20 = cut(p0, p1), cut(p2, p0)
            kept.append([[e01, p1, p2], [e01, p2, e20]])
    a, b, w = np.array(new_a), np.array(new_b), np.array(new_w)

    def grow(x: np.ndarray, axis: int) -> np.ndarray:
        xa, xb = np.take(x, a, axis=axis), np.take(x, b, axis=axis)
        shape = [1] * x.ndim
        shape[axis] = len(w)
        return np.concatenate([x, xa + (xb - xa) * w.reshape(shape).astype(x.dtype)], axis=axis)

    return grow(v, 0), np.concatenate(kept).astype(np.int64), [grow(x, x.ndim - 2) for x in attrs]


def seen_triangles(v: np.ndarray, t: np.ndarray, deltas: np.ndarray, names: list[str]) -> np.ndarray:
    """Triangles that win a pixel of a VISIBLE_SIZE render in some pose and head turn: the neutral
    and each shape alone at 1, and the mouth opened as far as the shapes go, each under every turn
    of TURNS; VISIBLE_SAMPLES training-like samples, each under one turn."""
    from facegraph.plugins.rigs.render import Camera, visible_fragments
    from facegraph.plugins.rigs.rig import ExclusionRule
    from facegraph.plugins.training.sampling import sample_weights

    n = len(names)
    poses = [np.zeros(n), *np.eye(n)]
    for extra in ([], ["mouthStretch_L", "mouthStretch_R"], ["mouthUpperUp_L", "mouthUpperUp_R", "mouthLowerDown_L",
                   "mouthLowerDown_R"], ["mouthSmile_L", "mouthSmile_R"], ["mouthFunnel"], ["mouthLeft"],
                  ["mouthRight"], ["jawLeft"], ["jawRight"], ["jawForward"]):
        w = np.zeros(n)
        w[[names.index(x) for x in ["jawOpen", *extra]]] = 1
        poses.append(w)
    jobs = [(w, turn) for w in poses for turn in TURNS]
    rules = [ExclusionRule(tuple(pair)) for pair, _ in RULES]
    samples = sample_weights(names, rules, VISIBLE_SAMPLES, seed=0).weights
    jobs += [(w, TURNS[i % len(TURNS)]) for i, w in enumerate(samples)]
    camera = Camera.framing(v, VISIBLE_SIZE)
    pivot = (v.min(0) + v.max(0)) / 2          # the renderer turns the head about this point too
    seen = np.zeros(len(t), bool)
    flat = deltas.reshape(n, -1)
    for w, (yaw, pitch) in jobs:
        turn = rotation("y", yaw) @ rotation("x", pitch)
        points = (v + (np.asarray(w, np.float32) @ flat).reshape(v.shape) - pivot) @ turn.T + pivot
        seen[visible_fragments(camera.project(points), t, VISIBLE_SIZE)[1]] = True
    return seen


def crop(data: dict, eyes: dict, col: np.ndarray, extra: np.ndarray | None = None):
    """The mesh a frontal render needs: (vertices, triangles, colours, deltas, old -> new vertex id[, extra]).

    `extra` (K, V, 3) per-vertex offsets (identity modes) are cut and kept as the deltas are."""
    v, t, parts, deltas = data["neutral"], data["triangles"], data["parts"], data["deltas"]
    part = part_of(len(v), parts)
    names = list(parts)
    drop = np.zeros(len(v), bool)
    for word in ("left", "right"):
        start, end = parts[f"eyeball_{word}_iris"]
        drop[start:end] = True                   # inside the sclera shell: never seen
    for eye in eyes.values():
        drop[eye["ids"][eye["angle"] > 100]] = True
    t = t[~drop[t].any(1)]
    # Skin: keep the face outline (frontal projection) in front of z = SKIN_Z_CUT (ears and the back
    # of the head are behind the face in the same projection); everything else is inside the outline.
    skin = np.isin(part, [names.index("face"), names.index("head_neck")])
    level = np.ones(len(v))
    level[skin] = np.minimum(signed_distance(v[skin, :2], face_outline(data)), v[skin, 2] - SKIN_Z_CUT)
    v, t, attrs = clip(v, t, level, [col, deltas] + ([] if extra is None else [extra]))
    col, deltas = attrs[0], attrs[1]

    def facing(points):
        n = np.cross(points[t[:, 1]] - points[t[:, 0]], points[t[:, 2]] - points[t[:, 0]])
        return n[:, 2] / np.maximum(np.linalg.norm(n, axis=1), 1e-12)

    toward = facing(v)
    for delta in deltas:
        toward = np.maximum(toward, facing(v + delta))
    t = t[toward > FACING]                       # back faces in every pose, even turned 20 deg: never seen
    # The mouth and eye sockets lie behind the gums, teeth and lids: keep only their triangles that
    # some pose shows (and VISIBLE_RINGS rings of neighbours, for poses not tried).
    part = np.concatenate([part, np.full(len(v) - len(part), names.index("face"))])   # cut vertices: skin
    sockets = np.isin(part, [names.index(n) for n in ("mouth_socket", "eye_socket_left", "eye_socket_right")])
    seen = seen_triangles(v, t, deltas, data["names"])
    for _ in range(VISIBLE_RINGS):
        near = np.zeros(len(v), bool)
        near[t[seen].ravel()] = True
        seen = near[t].any(1)
    t = t[seen | ~sockets[t].all(1)]
    used = np.zeros(len(v), bool)
    used[t.ravel()] = True
    new_id = np.full(len(v), -1)
    new_id[used] = np.arange(used.sum())
    if extra is not None:
        return v[used], new_id[t], col[used], deltas[:, used], new_id, attrs[2][:, used]
    return v[used], new_id[t], col[used], deltas[:, used], new_id


def identity_modes(data_path: Path, identities_path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(modes (K, V, 3) on the rig's vertices, the rig's neutral (V, 3)): the FaceKit's identity modes
    (ict_identities.npz) cut exactly as build() cuts the mesh, so person c is neutral + c @ modes."""
    data = load(data_path)
    eyes = eyeballs(data)
    add_gaze(data, eyes)
    with np.load(identities_path) as raw:
        modes = raw["modes"].astype(np.float32)
    vertices, _, _, _, _, cut = crop(data, eyes, colours(data, eyes), modes)
    return cut.astype(np.float32), vertices.astype(np.float32)


def build(data_path: Path, out: Path) -> dict:
    data = load(data_path)
    eyes = eyeballs(data)
    add_gaze(data, eyes)
    col = colours(data, eyes)
    vertices, triangles, col, deltas, new_id = crop(data, eyes, col)
    if (new_id[data["landmarks"]] < 0).any():
        raise SystemExit("a Multi-PIE landmark vertex was cropped away; widen face_outline")
    deltas[np.abs(deltas).max(axis=2) < THRESHOLD] = 0.0
    mesh = MorphMesh(vertices.astype(np.float32), triangles.astype(np.int32), col.astype(np.float32),
                     {n: deltas[i] for i, n in enumerate(data["names"])})
    out.mkdir(parents=True, exist_ok=True)
    write_gltf(out / "ict52.gltf", mesh, name="ict52", compact=True)
    shutil.copyfile(data_path.parent / "LICENSE", out / "LICENSE")
    rig = {
        "version": 1,
        "name": "ict52",
        "doc": "ICT FaceKit (USC Institute for Creative Technologies, MIT licence: LICENSE) neutral and its 53 "
               "expression shapes, cut to the face and coloured for a face tracker. Generated by generate.py; "
               "do not edit by hand.",
        "blendshapes": [shape_entry(n) for n in data["names"]],
        "rules": {"threshold": 0.05, "exclusive": [pair for pair, _ in RULES]},
        "geometry": {"format": "gltf", "path": "ict52.gltf"},
        "render": {"fill": 0.78},
        "landmarks": {"scheme": "multipie68",
                      "doc": "the 68 Multi-PIE / iBUG landmarks of the FaceKit (jaw 0-16, brows 17-26, nose 27-35, "
                             "eyes 36-47, outer lip 48-59, inner lip 60-67)",
                      "vertices": [int(i) for i in new_id[data["landmarks"]]]},
        "maya": {"node": "ict52_blendShape", "mesh": "ict52"},
    }
    header = ("# Generated by graphs/rigs/ict52/generate.py -- edit the script, not this file.\n"
              "# Exclusion rules, with the reason of each pair (see generate.py):\n"
              + "".join(f"#   {a} / {b}: {why}\n" for (a, b), why in RULES))
    (out / "rig.yaml").write_text(header + yaml.safe_dump(rig, sort_keys=False, width=120, default_flow_style=None),
                                  encoding="utf-8")
    moving = int((np.abs(deltas).max(axis=2) > 0).sum())
    return dict(vertices=len(vertices), triangles=len(triangles), moving=moving)


def shape_entry(name: str) -> dict:
    """name, au, side, region and the ARKit coefficient(s) the shape should move."""
    from facegraph.values.arkit import NAMES as ARKIT

    side = name[-1] if name[-2:] in ("_L", "_R") else "C"
    base = name[:-2] if side != "C" else name
    arkit = base + {"L": "Left", "R": "Right", "C": ""}[side]
    hint = [arkit] if arkit in ARKIT else [base] if base in ARKIT else []
    region = next(r for r in ("brow", "cheek", "eye", "jaw", "mouth", "nose") if base.startswith(r))
    entry = {"name": name, "side": side, "region": region}
    family = next((k for k in sorted(ARKIT_AU, key=len, reverse=True) if base.startswith(k)), None)
    if family is not None:
        entry = {"name": name, "au": ARKIT_AU[family], "side": side, "region": region}
    if hint:
        entry["arkit"] = hint
    return entry


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("data", nargs="?", default=str(DEFAULT_DATA), help=f"ict_facekit.npz (default {DEFAULT_DATA})")
    parser.add_argument("--out", default=str(HERE), help="output folder (default: next to this script)")
    args = parser.parse_args(argv)
    stats = build(Path(args.data), Path(args.out))
    print(f"wrote {Path(args.out) / 'ict52.gltf'}: {stats['vertices']} vertices, {stats['triangles']} triangles, "
          f"53 shapes, {stats['moving']} moving (shape, vertex) pairs; rig.yaml; LICENSE")
    return 0


if __name__ == "__main__":
    sys.exit(main())
