"""Load a rig's geometry (glTF morph targets or an OBJ set) into a Geometry in the rig's shape order."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from facegraph.engine.errors import did_you_mean

from facegraph.plugins.rigs.gltf import read_gltf
from facegraph.plugins.rigs.obj import read_obj
from facegraph.plugins.rigs.mesh import Geometry, RigError

if TYPE_CHECKING:   # the annotation only: rig.py imports this module
    from facegraph.plugins.rigs.rig import Rig


def load_geometry(rig: Rig) -> Geometry:
    """Every rig blendshape must have a morph target / shape file; extra targets are ignored."""
    ref = rig.geometry_ref
    if ref.format == "gltf":
        mesh = read_gltf(ref.path, ref.mesh, wanted=rig.names)
        missing = [n for n in rig.names if n not in mesh.targets]
        if missing:
            raise RigError(f"{ref.path}: no morph target '{missing[0]}' for rig '{rig.name}'"
                           f"{did_you_mean(missing[0], mesh.target_names)} ({len(missing)} of {len(rig.names)} "
                           f"blendshapes missing; targets: {', '.join(mesh.target_names[:8])}...)")
        neutral, triangles, colors = mesh.positions, mesh.triangles, mesh.colors
        deltas = np.stack([mesh.targets[n] for n in rig.names])
    else:
        neutral, triangles, colors = read_obj(ref.neutral)
        if not len(triangles):
            raise RigError(f"{ref.neutral}: the neutral OBJ has no faces ('f' lines)")
        deltas = np.empty((len(rig.names), len(neutral), 3), np.float32)
        base = rig.path.parent
        for i, name in enumerate(rig.names):
            shape_path = ref.shape_file(base, name)
            positions, _, _ = read_obj(shape_path, check_faces=False)
            if positions.shape != neutral.shape:
                raise RigError(f"{shape_path}: {len(positions)} vertices, expected {len(neutral)} like "
                               f"{ref.neutral.name} (shape '{name}')")
            deltas[i] = positions - neutral
    if colors is None:
        colors = np.full(neutral.shape, 0.8, np.float32)
    if rig.landmarks is not None and max(rig.landmarks.vertices) >= len(neutral):
        raise RigError(f"{rig.path}: 'landmarks.vertices': vertex {max(rig.landmarks.vertices)} does not exist "
                       f"(the mesh has {len(neutral)} vertices)")
    return Geometry(np.ascontiguousarray(neutral, np.float32), np.ascontiguousarray(triangles, np.int32),
                    np.clip(colors, 0, 1).astype(np.float32), np.ascontiguousarray(deltas, np.float32))
