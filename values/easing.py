"""Easing curves and value blends shared by filter.hold and animate.peak."""

from __future__ import annotations

import dataclasses

import numpy as np

from facegraph.values.face import Expression
from facegraph.values.weights import Weights

from facegraph.values.pose import blend_pose, ease_pose

EASINGS = ("linear", "smoothstep")


def smoothstep(x):
    """0 below 0, 1 above 1, the cubic 3x^2 - 2x^3 in between (scalars or arrays)."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def ease(s: float, curve: str) -> float:
    """`curve` at s, with s clamped to [0, 1]; both curves map 0 -> 0 and 1 -> 1 monotonically."""
    return float(smoothstep(s)) if curve == "smoothstep" else min(1.0, max(0.0, s))


def scale_value(value: Weights | Expression, amount: float, ease_pose_too: bool = True,
                meta: dict | None = None) -> Weights | Expression:
    """`value` moved toward neutral: values * amount (amount 1 = unchanged, 0 = all zeros).

    The pose (and a Weights' gaze) moves toward facing the camera by the same amount when `ease_pose_too`.
    `meta` is merged into the value's meta (Weights and each FaceExpression).
    """
    if isinstance(value, Weights):
        pose, gaze = value.pose, value.gaze
        if pose is not None and ease_pose_too:
            pose = ease_pose(pose, 1.0 - amount)
        if gaze is not None and ease_pose_too:
            gaze = gaze.scaled(amount)
        return Weights(value.names, np.asarray(value.values, np.float32) * np.float32(amount), True,
                       {**value.meta, **(meta or {})}, pose, gaze)
    faces = []
    for face in value.faces:
        pose = face.pose
        if pose is not None and ease_pose_too:
            pose = ease_pose(pose, 1.0 - amount)
        faces.append(dataclasses.replace(face, values=np.asarray(face.values) * np.float32(amount), pose=pose,
                                         meta={**face.meta, **(meta or {})}))
    return dataclasses.replace(value, faces=tuple(faces))


def blend_values(a: Weights | Expression, b: Weights | Expression, s: float) -> Weights | Expression:
    """`s` (0..1) of the way from `a` to `b`, in `b`'s shape: channels and faces that do not
    match in `a` (other names, other track ids) are taken from `b` as they are."""
    if isinstance(b, Weights):
        if isinstance(a, Weights) and a.names == b.names:
            return b.replace(a.values + (b.values - a.values) * np.float32(s))
        return b
    old = {f.track_id: f for f in a.faces} if isinstance(a, Expression) else {}
    faces = []
    for face in b.faces:
        prev = old.get(face.track_id)
        if prev is None or prev.names != face.names:
            faces.append(face)
            continue
        pose = face.pose
        if pose is not None and prev.pose is not None:
            pose = blend_pose(prev.pose, pose, s)
        faces.append(dataclasses.replace(face, values=prev.values + (face.values - prev.values) * np.float32(s),
                                         pose=pose))
    return dataclasses.replace(b, faces=tuple(faces))
