"""glTF 2.0 meshes with morph targets: read (.gltf with .bin or data: URIs, .glb) and write (.gltf + .bin).

Only what a blendshape rig needs: triangle primitives (mode 4), POSITION, optional COLOR_0,
indices, and morph-target POSITION deltas, named by `mesh.extras.targetNames` (the
convention Blender, Maya exporters and VRM use). Several primitives of one mesh are merged.
Node transforms are ignored: the mesh is used in its own coordinates (x right, y up, z
toward the viewer, as glTF defines). Sparse accessors are read and written (the writer stores a
target that moves fewer than half the vertices as indices + values of the moving ones only);
`write_gltf(..., compact=True)` also stores indices as uint16 when they fit and colours as
normalized uint8 (big scan rigs: graphs/rigs/ict52).
Every malformed file raises RigError naming the file and the offending element.
"""

from __future__ import annotations

import base64
import json
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from facegraph.engine.files import MB, inside, read_limited

from facegraph.plugins.rigs.mesh import RigError, degenerate_triangles

MAX_GEOMETRY_BYTES = 1024 * MB   # far above any face rig's glTF or buffer, far below a device's endless stream
MAX_ACCESSOR_COUNT = 4_000_000   # elements of one accessor: ict52 has 14k vertices and 85k indices

_COMPONENTS = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
_COUNTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}
_NORMALISED = {np.uint8: 255.0, np.uint16: 65535.0}


@dataclass
class MorphMesh:
    """One mesh: positions (V, 3), triangles (F, 3), colours (V, 3) or None, and named deltas."""

    positions: np.ndarray
    triangles: np.ndarray
    colors: np.ndarray | None
    targets: dict[str, np.ndarray]
    target_names: tuple[str, ...] = ()   # every morph target of the mesh (`targets` may hold only those asked for)


class _Reader:
    def __init__(self, path: Path):
        self.path = path
        data = self._read(path)
        self.bin_chunk: bytes | None = None
        if data[:4] == b"glTF":
            data = self._glb(data)
        try:
            self.doc = json.loads(data.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            self.fail(f"not valid glTF JSON: {exc}")
        except RecursionError:   # 100,000 nested brackets: Python's json recurses
            self.fail("not valid glTF JSON: nested too deep")
        if not isinstance(self.doc, dict):
            self.fail("not valid glTF JSON: expected an object at the top")
        version = str(self.doc.get("asset", {}).get("version", ""))
        if not version.startswith("2"):
            self.fail(f"'asset.version': expected 2.0, found {version or 'nothing'}")
        self._buffers: dict[int, bytes] = {}

    def fail(self, message: str):
        raise RigError(f"{self.path}: {message}")

    def _read(self, path: Path) -> bytes:
        try:
            return read_limited(path, MAX_GEOMETRY_BYTES, "glTF file")
        except OSError as exc:
            raise RigError(f"{path}: cannot read: {exc.strerror or exc}") from None

    def _glb(self, data: bytes) -> bytes:
        if len(data) < 20:
            self.fail("truncated GLB header")
        _, version, length = struct.unpack_from("<4sII", data)
        if version != 2:
            self.fail(f"GLB version {version}, expected 2")
        pos, json_chunk = 12, None
        while pos + 8 <= min(length, len(data)):
            size, kind = struct.unpack_from("<II", data, pos)
            chunk = data[pos + 8:pos + 8 + size]
            if len(chunk) != size:
                self.fail("truncated GLB chunk")
            if kind == 0x4E4F534A:
                json_chunk = chunk
            elif kind == 0x004E4942:
                self.bin_chunk = chunk
            pos += 8 + size
        if json_chunk is None:
            self.fail("GLB without a JSON chunk")
        return json_chunk

    def item(self, kind: str, index: Any) -> dict:
        items = self.doc.get(kind, [])
        if not isinstance(items, list):
            self.fail(f"'{kind}': expected a list, found {type(items).__name__}")
        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < len(items):
            self.fail(f"reference to {kind}[{index!r:.40}], but the file has {len(items)} {kind}")
        if not isinstance(items[index], dict):
            self.fail(f"{kind}[{index}]: expected an object, found {type(items[index]).__name__}")
        return items[index]

    def buffer(self, index: int) -> bytes:
        if index not in self._buffers:
            buf = self.item("buffers", index)
            uri = buf.get("uri")
            if uri is None:
                if self.bin_chunk is None:
                    self.fail(f"buffers[{index}] has no uri and there is no GLB binary chunk")
                data = self.bin_chunk
            elif uri.startswith("data:"):
                try:
                    data = base64.b64decode(uri.split(",", 1)[1], validate=True)
                except (IndexError, ValueError):
                    self.fail(f"buffers[{index}]: malformed data: URI")
            else:
                if inside(self.path.parent, uri) is None:   # absolute, `..` or a symlink out of the folder
                    self.fail(f"buffers[{index}]: uri {uri!r} points outside the rig folder")
                try:
                    data = read_limited(self.path.parent / uri, MAX_GEOMETRY_BYTES, "glTF buffer")
                except OSError as exc:
                    self.fail(f"buffers[{index}]: cannot read {uri}: {exc.strerror or exc}")
            if len(data) < buf.get("byteLength", 0):
                self.fail(f"buffers[{index}]: byteLength {buf.get('byteLength')} but {len(data)} bytes found")
            self._buffers[index] = data
        return self._buffers[index]

    def _view(self, index: int, offset: int, dtype, count: int, ncomp: int, where: str) -> np.ndarray:
        view = self.item("bufferViews", index)
        data = self.buffer(view.get("buffer", -1))
        for key, value in (("byteOffset", view.get("byteOffset", 0)), ("byteLength", view.get("byteLength", 0)),
                           ("byteStride", view.get("byteStride") or 0), ("accessor byteOffset", offset)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                self.fail(f"{where}: bufferViews[{index}] {key} must be a non-negative integer, found {value!r}")
        start = view.get("byteOffset", 0) + offset
        item_size = np.dtype(dtype).itemsize * ncomp
        stride = view.get("byteStride") or item_size
        need = stride * (count - 1) + item_size if count else 0
        if start + need > view.get("byteOffset", 0) + view.get("byteLength", 0) or start + need > len(data):
            self.fail(f"{where}: {count} x {item_size} bytes do not fit in bufferViews[{index}]")
        if stride == item_size:
            return np.frombuffer(data, dtype, count * ncomp, start).reshape(count, ncomp)
        rows = np.lib.stride_tricks.as_strided(np.frombuffer(data, np.uint8, need, start), (count, item_size),
                                               (stride, 1))
        return rows.copy().view(dtype).reshape(count, ncomp)

    def accessor(self, index: int) -> np.ndarray:
        acc = self.item("accessors", index)
        where = f"accessors[{index}]"
        dtype = _COMPONENTS.get(acc.get("componentType"))
        ncomp = _COUNTS.get(acc.get("type"))
        count = acc.get("count")
        if dtype is None or ncomp is None or not isinstance(count, int) or count < 0:
            self.fail(f"{where}: bad componentType/type/count "
                      f"({acc.get('componentType')}, {acc.get('type')}, {count})")
        if count > MAX_ACCESSOR_COUNT:   # without a bufferView, 10^12 zeros were allocated from 60 bytes of JSON
            self.fail(f"{where}: count {count:,} over the limit of {MAX_ACCESSOR_COUNT:,} for a face rig")
        if "bufferView" in acc:
            out = self._view(acc["bufferView"], acc.get("byteOffset", 0), dtype, count, ncomp, where).astype(np.float64)
        else:
            out = np.zeros((count, ncomp))
        if acc.get("normalized") and dtype in _NORMALISED:
            out = out / _NORMALISED[dtype]
        sparse = acc.get("sparse")
        if sparse:
            n = sparse.get("count", 0)
            idx_spec, val_spec = sparse.get("indices", {}), sparse.get("values", {})
            idx_dtype = _COMPONENTS.get(idx_spec.get("componentType"))
            if idx_dtype is None:
                self.fail(f"{where}.sparse.indices: bad componentType {idx_spec.get('componentType')}")
            ids = self._view(idx_spec.get("bufferView", -1), idx_spec.get("byteOffset", 0), idx_dtype, n, 1,
                             f"{where}.sparse.indices")[:, 0].astype(np.int64)
            vals = self._view(val_spec.get("bufferView", -1), val_spec.get("byteOffset", 0), dtype, n, ncomp,
                              f"{where}.sparse.values")
            if n and (ids.min() < 0 or ids.max() >= count):
                self.fail(f"{where}.sparse: index out of range 0..{count - 1}")
            out = out.copy()
            out[ids] = vals
        if not np.all(np.isfinite(out)):
            self.fail(f"{where}: contains NaN or infinite values")
        return out


def read_document(path: str | Path) -> dict:
    """The glTF JSON of a .gltf, .glb or .vrm file (bounded, checked as a glTF 2.0 object); RigError otherwise."""
    return _Reader(Path(path)).doc


def read_gltf(path: str | Path, mesh: int | str | None = None, wanted=None) -> MorphMesh:
    """Read one mesh (index, name, or by default the first that has morph targets); RigError when malformed.

    `wanted` (names): decode only those morph targets (a rig of one shape on a file of 5,000 targets
    decoded all of them, 3.4 GB); `target_names` still lists every one."""
    try:
        return _read_gltf(path, mesh, None if wanted is None else set(wanted))
    except (AttributeError, TypeError, KeyError, IndexError, ValueError, OverflowError) as exc:
        # a field of the wrong JSON type somewhere the checks above do not look (found by tests/fuzz)
        raise RigError(f"{path}: malformed glTF (a field of the wrong type or size): {type(exc).__name__}: "
                       f"{str(exc)[:160]}") from None


def _read_gltf(path: str | Path, mesh: int | str | None, wanted: set | None = None) -> MorphMesh:
    reader = _Reader(Path(path))
    meshes = reader.doc.get("meshes") or []
    if not meshes:
        reader.fail("no meshes in the file")
    if mesh is None:
        index = next((i for i, m in enumerate(meshes) if any(p.get("targets") for p in m.get("primitives", []))), 0)
    elif isinstance(mesh, str):
        found = [i for i, m in enumerate(meshes) if m.get("name") == mesh]
        if not found:
            reader.fail(f"no mesh named {mesh!r} (meshes: {', '.join(str(m.get('name')) for m in meshes)})")
        index = found[0]
    else:
        index = mesh
    spec = reader.item("meshes", index)
    names = (spec.get("extras") or {}).get("targetNames")
    prims = spec.get("primitives") or []
    if not prims:
        reader.fail(f"meshes[{index}] has no primitives")
    n_targets = len(prims[0].get("targets") or [])
    if names is None:
        names = [f"target{i}" for i in range(n_targets)]
    if not isinstance(names, list) or len(names) != n_targets or len(set(names)) != len(names):
        reader.fail(f"meshes[{index}].extras.targetNames: expected {n_targets} unique names (one per morph "
                    f"target), found {names!r}"[:300])
    positions, triangles, colors = [], [], []
    targets = {n: [] for n in names if wanted is None or n in wanted}
    offset = 0
    for p, prim in enumerate(prims):
        where = f"meshes[{index}].primitives[{p}]"
        if prim.get("mode", 4) != 4:
            reader.fail(f"{where}: mode {prim.get('mode')}; only triangles (4) are supported")
        attrs = prim.get("attributes") or {}
        if "POSITION" not in attrs:
            reader.fail(f"{where}: no POSITION attribute")
        pos = reader.accessor(attrs["POSITION"])
        if pos.shape[1] != 3:
            reader.fail(f"{where}: POSITION must be VEC3")
        nv = len(pos)
        if "indices" in prim:
            idx = reader.accessor(prim["indices"]).astype(np.int64).reshape(-1)
        else:
            idx = np.arange(nv)
        if len(idx) % 3:
            reader.fail(f"{where}: {len(idx)} indices is not a multiple of 3")
        if len(idx) and (idx.min() < 0 or idx.max() >= nv):
            reader.fail(f"{where}: index {int(idx.max())} out of range for {nv} vertices")
        bad = degenerate_triangles(pos, idx)
        if bad:
            k, why, count = bad
            reader.fail(f"{where}: triangle {k} (vertices {', '.join(map(str, idx[3 * k:3 * k + 3]))}) is "
                        f"degenerate: {why} ({count} of {len(idx) // 3} triangles)")
        col = reader.accessor(attrs["COLOR_0"])[:, :3] if "COLOR_0" in attrs else np.full((nv, 3), 0.8)
        if len(col) != nv:
            reader.fail(f"{where}: COLOR_0 has {len(col)} entries for {nv} vertices")
        prim_targets = prim.get("targets") or []
        if len(prim_targets) != n_targets:
            reader.fail(f"{where}: {len(prim_targets)} morph targets, expected {n_targets} like primitive 0")
        for name, target in zip(names, prim_targets):
            if name not in targets:
                continue
            if "POSITION" not in target:
                delta = np.zeros((nv, 3))
            else:
                delta = reader.accessor(target["POSITION"])
            if delta.shape != (nv, 3):
                reader.fail(f"{where}: morph target {name!r} has {delta.shape[0]} positions for {nv} vertices")
            targets[name].append(delta)
        positions.append(pos)
        triangles.append(idx.reshape(-1, 3) + offset)
        colors.append(col)
        offset += nv
    if not sum(len(t) for t in triangles):
        reader.fail(f"meshes[{index}]: no triangles")
    return MorphMesh(np.concatenate(positions).astype(np.float32), np.concatenate(triangles).astype(np.int32),
                     np.concatenate(colors).astype(np.float32),
                     {n: np.concatenate(d).astype(np.float32) for n, d in targets.items()}, tuple(names))


def write_gltf(path: str | Path, mesh: MorphMesh, name: str = "face", compact: bool = False) -> None:
    """Write `mesh` as PATH (.gltf JSON) plus PATH with .bin (positions, colours, indices, targets).

    A target moving fewer than half the vertices is stored sparse. `compact`: triangle and sparse
    indices as uint16 when every index fits (< 65535), COLOR_0 as normalized uint8 RGBA (colours
    rounded to 1/255), and each target in whichever encoding (dense or sparse) is smaller.
    """
    path = Path(path)
    bin_path = path.with_suffix(".bin")
    chunks: list[bytes] = []
    views: list[dict] = []
    accessors: list[dict] = []

    def add(array: np.ndarray, kind: str, component: int, target: int | None, minmax: bool = False) -> int:
        data = np.ascontiguousarray(array).tobytes()
        offset = sum(len(c) for c in chunks)
        chunks.append(data + b"\0" * (-len(data) % 4))
        view = {"buffer": 0, "byteOffset": offset, "byteLength": len(data)}
        if target is not None:
            view["target"] = target
        views.append(view)
        acc = {"bufferView": len(views) - 1, "componentType": component, "count": len(array), "type": kind}
        if minmax:
            acc["min"] = array.min(axis=0).tolist()
            acc["max"] = array.max(axis=0).tolist()
        accessors.append(acc)
        return len(accessors) - 1

    short = compact and len(mesh.positions) < 65535   # 65535 itself is reserved (primitive restart)
    index_type, index_component = (np.uint16, 5123) if short else (np.uint32, 5125)
    attributes = {"POSITION": add(mesh.positions.astype(np.float32), "VEC3", 5126, 34962, True)}
    if mesh.colors is not None and compact:
        rgba = np.full((len(mesh.colors), 4), 255, np.uint8)   # 4 bytes: vertex attributes are 4-byte aligned
        rgba[:, :3] = np.round(np.clip(mesh.colors, 0, 1) * 255)
        attributes["COLOR_0"] = add(rgba, "VEC4", 5121, 34962)
        accessors[attributes["COLOR_0"]]["normalized"] = True
    elif mesh.colors is not None:
        attributes["COLOR_0"] = add(mesh.colors.astype(np.float32), "VEC3", 5126, 34962)
    indices = add(mesh.triangles.astype(index_type).reshape(-1, 1), "SCALAR", index_component, 34963)
    accessors[indices]["type"] = "SCALAR"
    targets = []
    for delta in mesh.targets.values():
        delta = delta.astype(np.float32)
        moving = np.flatnonzero(np.any(delta != 0, axis=1))
        # Sparse costs an index + 12 bytes per moving vertex; compact picks the smaller encoding.
        dense = (len(moving) * (np.dtype(index_type).itemsize + 12) >= len(delta) * 12 if compact
                 else len(moving) >= len(delta) // 2)
        if dense:
            targets.append({"POSITION": add(delta, "VEC3", 5126, 34962, True)})
            continue
        if not len(moving):  # an accessor without bufferView or sparse reads as zeros
            accessors.append({"componentType": 5126, "count": len(delta), "type": "VEC3",
                              "min": [0.0] * 3, "max": [0.0] * 3})
            targets.append({"POSITION": len(accessors) - 1})
            continue
        # Most shapes move a small region: store them sparse (indices + values), as glTF allows.
        idx = add(moving.astype(index_type).reshape(-1, 1), "SCALAR", index_component, None)
        val = add(delta[moving], "VEC3", 5126, None)
        for helper_acc in (idx, val):
            accessors[helper_acc]["_drop"] = True
        acc = {"componentType": 5126, "count": len(delta), "type": "VEC3",
               "min": delta.min(axis=0).tolist(), "max": delta.max(axis=0).tolist(),
               "sparse": {"count": int(len(moving)),
                          "indices": {"bufferView": accessors[idx]["bufferView"], "componentType": index_component},
                          "values": {"bufferView": accessors[val]["bufferView"]}}}
        accessors.append(acc)
        targets.append({"POSITION": len(accessors) - 1})
    # Helper accessors of sparse targets only reserved buffer views; remove them and renumber.
    keep = [i for i, a in enumerate(accessors) if not a.get("_drop")]
    renumber = {old: new for new, old in enumerate(keep)}
    accessors = [accessors[i] for i in keep]
    attributes = {k: renumber[v] for k, v in attributes.items()}
    indices = renumber[indices]
    targets = [{"POSITION": renumber[t["POSITION"]]} for t in targets]
    blob = b"".join(chunks)
    doc = {
        "asset": {"version": "2.0", "generator": "facegraph"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0, "name": name}],
        "meshes": [{"name": name, "primitives": [{"attributes": attributes, "indices": indices, "mode": 4,
                                                   "targets": targets}],
                    "weights": [0.0] * len(targets), "extras": {"targetNames": list(mesh.targets)}}],
        "buffers": [{"uri": bin_path.name, "byteLength": len(blob)}],
        "bufferViews": views, "accessors": accessors,
    }
    bin_path.write_bytes(blob)
    path.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
