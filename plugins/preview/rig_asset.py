"""The rig the preview page animates: its glTF (and buffers) held in memory, plus name aliases.

A glTF/GLB rig is served as its own files (the .gltf and the buffer files it names, each
inside the rig's folder); an OBJ rig is exported to glTF once (rigs/gltf.py's writer, in a
temporary folder that is removed at once). Everything is read at open(), so the page can only
ever fetch these few byte strings, never a path of its choosing.
"""

from __future__ import annotations

import json
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from facegraph.engine.files import MB, read_limited
from facegraph.plugins.rigs.gltf import MAX_GEOMETRY_BYTES, MorphMesh, write_gltf
from facegraph.plugins.rigs.rig import Rig, RigError, load_rig

TYPES = {".gltf": "model/gltf+json", ".glb": "model/gltf-binary", ".bin": "application/octet-stream"}


@dataclass
class RigAsset:
    """`files` {url name: bytes}; `entry` the glTF's name; `alias` {weight name: [rig shapes]}.

    `prefix` puts the files under /rig/PREFIX: a page can switch between several rigs.
    """

    name: str
    entry: str
    files: dict[str, bytes] = field(default_factory=dict)
    shapes: tuple[str, ...] = ()
    alias: dict[str, list[str]] = field(default_factory=dict)
    prefix: str = ""

    def describe(self) -> dict:
        """What the page needs to load and drive the rig."""
        return {"name": self.name, "url": f"/rig/{self.prefix}{self.entry}", "shapes": list(self.shapes),
                "alias": self.alias}

    def served(self) -> dict[str, bytes]:
        """{path under /rig/: bytes} of this rig's files."""
        return {self.prefix + name: data for name, data in self.files.items()}


def arkit_alias(rig: Rig) -> dict[str, list[str]]:
    """ARKit name -> the rig shapes that stand for it alone (a shape whose `arkit` hint is that one name).

    So weights named like ARKit (regressor.blendshapes, mapper.rename arkit) move a rig with
    its own names (facs50's AU26 for jawOpen); a name the rig has itself is never aliased.
    """
    own = set(rig.names)
    alias: dict[str, list[str]] = {}
    for shape in rig.shapes:
        if len(shape.arkit) == 1 and shape.arkit[0] not in own:
            alias.setdefault(shape.arkit[0], []).append(shape.name)
    return alias


def _inside(base: Path, relative: str, rig_path: Path) -> Path:
    path = (base / relative).resolve()
    if base.resolve() not in path.parents:
        raise RigError(f"{rig_path}: buffer {relative!r} points outside the rig folder")
    return path


def _own_files(rig: Rig) -> tuple[str, dict[str, bytes]]:
    """The rig's glTF or GLB and every external buffer it names."""
    path = Path(rig.geometry_ref.path)
    try:
        data = read_limited(path, MAX_GEOMETRY_BYTES, "glTF file")
    except OSError as exc:
        raise RigError(f"{path}: cannot read: {exc.strerror or exc}") from None
    files = {path.name: data}
    if path.suffix.lower() == ".gltf":
        try:
            doc = json.loads(data)
        except (ValueError, RecursionError):
            raise RigError(f"{path}: not valid glTF JSON") from None
        for buffer in doc.get("buffers") or []:
            uri = buffer.get("uri", "") if isinstance(buffer, dict) else ""
            if uri and not uri.startswith("data:"):
                if "/" in uri or "\\" in uri:
                    raise RigError(f"{path}: buffer {uri!r}: the preview serves buffers next to the glTF only")
                buffer_path = _inside(path.parent, uri, rig.path)
                try:
                    files[uri] = read_limited(buffer_path, MAX_GEOMETRY_BYTES, "glTF buffer")
                except OSError as exc:
                    raise RigError(f"{buffer_path}: cannot read: {exc.strerror or exc}") from None
    return path.name, files


def _exported(rig: Rig) -> tuple[str, dict[str, bytes]]:
    """An OBJ rig as glTF: written to a temporary folder, read back, the folder removed."""
    geometry = rig.geometry()
    mesh = MorphMesh(geometry.neutral, geometry.triangles, geometry.colors,
                     {name: geometry.deltas[i] for i, name in enumerate(rig.names)})
    with tempfile.TemporaryDirectory(prefix="facegraph-preview-") as folder:
        out = Path(folder) / f"{rig.name}.gltf"
        write_gltf(out, mesh, rig.name, compact=True)
        return out.name, {p.name: p.read_bytes() for p in Path(folder).iterdir()}


def load_rig_asset(path: str, prefix: str = "") -> RigAsset:
    """RigAsset of the rig file at `path`; RigError (file and field named) when it cannot be served."""
    rig = load_rig(path)
    if rig.geometry_ref.format == "gltf":
        entry, files = _own_files(rig)
    else:
        entry, files = _exported(rig)
    if sum(map(len, files.values())) > 512 * MB:
        raise RigError(f"{path}: the rig's files exceed 512 MB, too large for a browser preview")
    return RigAsset(rig.name, entry, files, rig.names, arkit_alias(rig), prefix)
