"""Reader for MediaPipe's geometry_pipeline_metadata_landmarks.binarypb (the canonical face).

Schema (face_geometry/proto/geometry_pipeline_metadata.proto, mesh_3d.proto)::

    GeometryPipelineMetadata { 1: Mesh3d canonical_mesh; 2: repeated WeightedLandmarkRef
                               procrustes_landmark_basis; 3: InputSource input_source }
    Mesh3d { 1: vertex_type (0 = VERTEX_PT: x, y, z, u, v); 2: primitive_type (0 = TRIANGLE);
             3: repeated float vertex_buffer; 4: repeated uint32 index_buffer }
    WeightedLandmarkRef { 1: uint32 landmark_id; 2: float weight }

The file is proto2 with *unpacked* repeated fields (one tag per float); this small
wire-format reader accepts packed and unpacked encodings, so no protobuf dependency.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CanonicalFace:
    """468 vertices in cm (x, y, z), their UVs, 898 triangles, and the Procrustes weights (468,)."""

    vertices: np.ndarray
    uv: np.ndarray
    triangles: np.ndarray
    weights: np.ndarray


def _varint(buf: bytes, pos: int) -> tuple[int, int]:
    result = shift = 0
    while True:
        byte = buf[pos]
        pos += 1
        result |= (byte & 0x7F) << shift
        if not byte & 0x80:
            return result, pos
        shift += 7


def read_fields(buf: bytes) -> dict[int, list[tuple[int, object]]]:
    """One message level: {field number: [(wire type, raw value)]}."""
    fields: dict[int, list] = {}
    pos = 0
    while pos < len(buf):
        key, pos = _varint(buf, pos)
        number, wire = key >> 3, key & 7
        if wire == 0:
            value, pos = _varint(buf, pos)
        elif wire == 1:
            value, pos = buf[pos:pos + 8], pos + 8
        elif wire == 2:
            length, pos = _varint(buf, pos)
            value, pos = buf[pos:pos + length], pos + length
        elif wire == 5:
            value, pos = buf[pos:pos + 4], pos + 4
        else:
            raise ValueError(f"unsupported protobuf wire type {wire}")
        fields.setdefault(number, []).append((wire, value))
    return fields


def _floats(items) -> list[float]:
    out: list[float] = []
    for wire, value in items:
        if wire == 2:  # packed
            out.extend(struct.unpack(f"<{len(value) // 4}f", value))
        else:
            out.append(struct.unpack("<f", value)[0])
    return out


def _uints(items) -> list[int]:
    out: list[int] = []
    for wire, value in items:
        if wire == 2:  # packed
            pos = 0
            while pos < len(value):
                number, pos = _varint(value, pos)
                out.append(number)
        else:
            out.append(value)
    return out


def _scalar(fields, number, default=0):
    return fields[number][0][1] if number in fields else default


def parse_canonical_face(buf: bytes) -> CanonicalFace:
    """Decode the metadata file; ValueError when it is not a triangle mesh of x, y, z, u, v vertices."""
    top = read_fields(buf)
    if 1 not in top:
        raise ValueError("geometry metadata has no canonical_mesh")
    mesh = read_fields(top[1][0][1])
    if _scalar(mesh, 1) != 0 or _scalar(mesh, 2) != 0:
        raise ValueError("geometry metadata: expected VERTEX_PT triangles")
    vertex_buffer = np.array(_floats(mesh.get(3, [])), np.float64).reshape(-1, 5)
    triangles = np.array(_uints(mesh.get(4, [])), np.int64).reshape(-1, 3)
    weights = np.zeros(len(vertex_buffer))
    for _, raw in top.get(2, []):
        ref = read_fields(raw)
        weight = struct.unpack("<f", ref[2][0][1])[0] if 2 in ref else 0.0
        weights[_scalar(ref, 1)] = weight
    return CanonicalFace(vertex_buffer[:, :3].copy(), vertex_buffer[:, 3:].copy(), triangles, weights)
