"""The msgpack wire format of sink.zmq / source.zmq (schema version 1). No pickle, ever.

A message is one msgpack map:

    {"v": 1, "kind": "packet", "seq": int, "t": float, "source": str, "type": port type name,
     "payload": ...}
    {"v": 1, "kind": "end", "source": str}        # the sender closed: receivers may stop

An array anywhere in a payload is {"dtype": numpy dtype string such as "<f4" or "|u1",
"shape": [int, ...], "data": bytes (C order)}; only bool/int/uint/float dtypes are accepted.
Payloads by type:

    Weights     {"names": [str], "values": array float32, "face": bool, and when known "pose": pose
                 (as in Expression), "gaze": [left_yaw, left_pitch, right_yaw, right_pitch]}
    Frame       array (HxWx3 uint8, BGR) or {"jpeg": bytes} (decoded back to BGR)
    Faces       {"image_size": [w, h], "faces": [{"box": array(4), "keypoints": array(6,2),
                 "score": float, "track_id": int}]}
    Landmarks   {"image_size": [w, h], "faces": [{"points": array(N,3), "presence": float,
                 "track_id": int}]}
    Expression  {"regressor": str, "image_size": [w, h] | null, "faces": [{"names": [str],
                 "values": array, "track_id": int, "meta": map, "pose": null | {"rotation":
                 array(3,3), "translation": array(3), "yaw": f, "pitch": f, "roll": f}}]}
    other       plain msgpack values (numbers, strings, lists, maps), arrays as above
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import cv2
import msgpack
import numpy as np

from facegraph.values.face import (Expression, Face, FaceExpression, FaceLandmarks, Faces, Gaze, Landmarks, Pose)
from facegraph.values.weights import Weights
from facegraph.plugins.sources.image_size import MAX_PIXELS, check_declared_size

VERSION = 1
_DTYPE_KINDS = frozenset("biuf")


class WireError(ValueError):
    """A message that does not follow the schema (dropped and counted by the receiver)."""


# --- arrays ------------------------------------------------------------------------------------
def pack_array(array: np.ndarray) -> dict:
    array = np.ascontiguousarray(array)
    if array.dtype.kind not in _DTYPE_KINDS:
        raise WireError(f"cannot send an array of dtype {array.dtype}")
    return {"dtype": array.dtype.str, "shape": list(array.shape), "data": array.tobytes()}


def unpack_array(obj: Any, name: str = "array") -> np.ndarray:
    if not isinstance(obj, Mapping) or set(obj) != {"dtype", "shape", "data"}:
        raise WireError(f"{name}: expected an array map (dtype, shape, data)")
    try:
        dtype = np.dtype(obj["dtype"])
    except (TypeError, ValueError):
        raise WireError(f"{name}: unknown dtype {obj['dtype']!r}") from None
    shape = obj["shape"]
    if dtype.kind not in _DTYPE_KINDS or not isinstance(obj["data"], bytes) or not isinstance(shape, list) \
            or not all(isinstance(n, int) and n >= 0 for n in shape):
        raise WireError(f"{name}: bad dtype, shape or data")
    if int(np.prod(shape, dtype=np.int64)) * dtype.itemsize != len(obj["data"]):
        raise WireError(f"{name}: shape {shape} of {dtype} does not match {len(obj['data'])} bytes")
    array = np.frombuffer(obj["data"], dtype).reshape(shape)  # read-only view: values stay immutable
    return array


def _generic(value: Any) -> Any:
    """Plain values for an untyped payload; arrays become array maps."""
    if isinstance(value, np.ndarray):
        return pack_array(value)
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Mapping):
        return {str(k): _generic(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_generic(v) for v in value]
    if value is None or isinstance(value, (bool, int, float, str, bytes)):
        return value
    raise WireError(f"cannot send a value of type {type(value).__name__}")


MAX_DEPTH = 32   # nesting of an untyped payload or a meta map; a 1 KB message 1,000 lists deep hit RecursionError


def _ungeneric(value: Any, depth: int = 0) -> Any:
    if depth > MAX_DEPTH:
        raise WireError(f"payload nested deeper than {MAX_DEPTH} levels")
    if isinstance(value, Mapping):
        if set(value) == {"dtype", "shape", "data"}:
            return unpack_array(value)
        return {k: _ungeneric(v, depth + 1) for k, v in value.items()}
    if isinstance(value, list):
        return [_ungeneric(v, depth + 1) for v in value]
    return value


# --- typed payloads ----------------------------------------------------------------------------
def _pose(pose: Pose | None) -> dict | None:
    if pose is None:
        return None
    return {"rotation": pack_array(pose.rotation), "translation": pack_array(pose.translation),
            "yaw": float(pose.yaw), "pitch": float(pose.pitch), "roll": float(pose.roll)}


def _unpose(p: Mapping | None) -> Pose | None:
    if p is None:
        return None
    return Pose(unpack_array(p["rotation"]), unpack_array(p["translation"]), float(p["yaw"]), float(p["pitch"]),
                float(p["roll"]))


def encode_payload(value: Any, jpeg_quality: int = 0) -> tuple[str, Any]:
    """(port type name, payload) for a packet value; `jpeg_quality` > 0 compresses frames."""
    if isinstance(value, Weights):
        payload = {"names": list(value.names), "values": pack_array(value.values), "face": value.face}
        if value.pose is not None:
            payload["pose"] = _pose(value.pose)
        if value.gaze is not None:
            payload["gaze"] = [float(v) for v in value.gaze.as_tuple()]
        return "Weights", payload
    if isinstance(value, np.ndarray) and value.dtype == np.uint8 and value.ndim in (2, 3):
        if jpeg_quality:
            ok, data = cv2.imencode(".jpg", value, [cv2.IMWRITE_JPEG_QUALITY, jpeg_quality])
            if not ok:
                raise WireError("JPEG encoding failed")
            return "Frame", {"jpeg": data.tobytes()}
        return "Frame", pack_array(value)
    if isinstance(value, Faces):
        return "Faces", {"image_size": list(value.image_size), "faces": [
            {"box": pack_array(f.box), "keypoints": pack_array(f.keypoints), "score": float(f.score),
             "track_id": int(f.track_id)} for f in value.faces]}
    if isinstance(value, Landmarks):
        return "Landmarks", {"image_size": list(value.image_size), "faces": [
            {"points": pack_array(f.points), "presence": float(f.presence), "track_id": int(f.track_id),
             "mirrored": bool(f.mirrored)} for f in value.faces]}
    if isinstance(value, Expression):
        return "Expression", {
            "regressor": value.regressor,
            "image_size": list(value.image_size) if value.image_size is not None else None,
            "faces": [{"names": list(f.names), "values": pack_array(f.values), "track_id": int(f.track_id),
                       "meta": _generic(dict(f.meta)), "pose": _pose(f.pose)} for f in value.faces]}
    return "Any", _generic(value)


def _names(obj: Any) -> tuple[str, ...]:
    """Coefficient or shape names from a peer: a list of distinct strings, checked at the source."""
    if not isinstance(obj, list) or not all(isinstance(n, str) for n in obj):
        raise WireError(f"names: expected a list of strings, found {type(obj).__name__}")
    if len(set(obj)) != len(obj):
        raise WireError("names: a name appears twice")
    return tuple(obj)


def _finite(values: np.ndarray) -> np.ndarray:
    """float32 values from a peer; NaN or inf is refused here rather than forwarded to a receiver."""
    values = np.asarray(values, np.float32)
    if not np.isfinite(values).all():
        raise WireError(f"values: {int((~np.isfinite(values)).sum())} NaN or infinite")
    return values


def _flag(obj: Any, name: str) -> bool:
    if not isinstance(obj, bool):
        raise WireError(f"'{name}': expected true or false, found {type(obj).__name__}")
    return obj


def _size(obj: Any) -> tuple[int, int]:
    if not isinstance(obj, list) or len(obj) != 2:
        raise WireError("image_size: expected [w, h]")
    return int(obj[0]), int(obj[1])


def decode_payload(type_name: str, payload: Any) -> Any:
    """The value class for `type_name` rebuilt from its payload; raises WireError."""
    try:
        if type_name == "Weights":
            gaze = payload.get("gaze")
            return Weights(_names(payload["names"]), _finite(unpack_array(payload["values"], "values")),
                           bool(payload.get("face", True)), {}, _unpose(payload.get("pose")),
                           None if gaze is None else Gaze(*(float(v) for v in gaze)))
        if type_name == "Frame":
            if isinstance(payload, Mapping) and "jpeg" in payload:
                check_declared_size(payload["jpeg"], MAX_PIXELS, "JPEG frame")   # before decoding: bombs
                frame = cv2.imdecode(np.frombuffer(payload["jpeg"], np.uint8), cv2.IMREAD_COLOR)
                if frame is None:
                    raise WireError("JPEG frame does not decode")
            else:
                frame = unpack_array(payload, "frame")
                if frame.dtype != np.uint8 or frame.ndim not in (2, 3):
                    raise WireError(f"frame: expected HxW(xC) uint8, found {frame.dtype} {frame.shape}")
            frame.setflags(write=False)
            return frame
        if type_name == "Faces":
            return Faces(tuple(Face(unpack_array(f["box"]), unpack_array(f["keypoints"]), float(f["score"]),
                                    int(f["track_id"])) for f in payload["faces"]), _size(payload["image_size"]))
        if type_name == "Landmarks":
            return Landmarks(tuple(FaceLandmarks(unpack_array(f["points"]), float(f["presence"]),
                                                 int(f["track_id"]), _flag(f.get("mirrored", False), "mirrored"))
                                   for f in payload["faces"]),
                             _size(payload["image_size"]))
        if type_name == "Expression":
            faces = []
            for f in payload["faces"]:
                faces.append(FaceExpression(_names(f["names"]), _finite(unpack_array(f["values"])), _unpose(f.get("pose")),
                                            int(f["track_id"]), _ungeneric(f.get("meta") or {})))
            size = payload.get("image_size")
            return Expression(tuple(faces), str(payload.get("regressor", "")),
                              _size(size) if size is not None else None)
        return _ungeneric(payload)
    except WireError:
        raise
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise WireError(f"{type_name} payload: {type(exc).__name__}: {exc}") from None


# --- messages ----------------------------------------------------------------------------------
def encode_packet(value: Any, seq: int, t: float, source: str, jpeg_quality: int = 0) -> bytes:
    type_name, payload = encode_payload(value, jpeg_quality)
    return msgpack.packb({"v": VERSION, "kind": "packet", "seq": int(seq), "t": float(t), "source": source,
                          "type": type_name, "payload": payload}, use_bin_type=True)


def encode_end(source: str) -> bytes:
    return msgpack.packb({"v": VERSION, "kind": "end", "source": source}, use_bin_type=True)


def decode_message(data: bytes, expect: str = "Any") -> dict:
    """The message map, payload decoded into `value` for packets; raises WireError.

    With `expect` (a port type name) a packet of another type is refused before its payload is
    decoded: a receiver never spends work on, or trips over, what it would drop anyway.
    """
    try:
        message = msgpack.unpackb(data, raw=False, strict_map_key=True)
    except Exception as exc:  # msgpack raises several unrelated types for garbage input
        raise WireError(f"not msgpack: {type(exc).__name__}") from None
    if not isinstance(message, dict) or message.get("v") != VERSION:
        version = message.get("v") if isinstance(message, dict) else None
        raise WireError(f"expected a schema version {VERSION} message, found version {version!r}")
    kind = message.get("kind")
    if kind == "end":
        return message
    if kind != "packet":
        raise WireError(f"unknown message kind {kind!r}")
    seq, t = message.get("seq"), message.get("t")
    if not isinstance(seq, int) or not isinstance(t, (int, float)) or not isinstance(message.get("type"), str):
        raise WireError("packet without int seq, float t and str type")
    if isinstance(t, float) and not math.isfinite(t):   # a NaN time reached CSV files as `nan` time stamps
        raise WireError(f"packet with a non-finite time t={t!r}")
    if expect != "Any" and message["type"] != expect:
        raise WireError(f"message of type {message['type']} on a {expect} source")
    try:
        message["value"] = decode_payload(message["type"], message.get("payload"))
    except RecursionError:  # msgpack nests without limit; the typed decoders recurse over it
        raise WireError("payload nested too deep to decode") from None
    return message
