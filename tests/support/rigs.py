"""Small rigs written by tests: a two-triangle quad with two morph targets, as glTF or as an OBJ set."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np

from facegraph.plugins.rigs.gltf import MorphMesh, write_gltf
from facegraph.plugins.rigs.obj import write_obj

QUAD = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
QUAD_TRIS = np.array([[0, 1, 2], [0, 2, 3]], np.int32)
LIFT = np.array([[0, 0, 0], [0, 0, 0], [0, 0.5, 0], [0, 0.5, 0]], np.float32)   # top edge up
WIDEN = np.array([[-0.5, 0, 0], [0.5, 0, 0], [0.5, 0, 0], [-0.5, 0, 0]], np.float32)
COLORS = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]], np.float32)


def rig_yaml(geometry: str, extra: str = "") -> str:
    return textwrap.dedent(f"""\
        name: quad
        blendshapes:
          - {{name: lift, au: 1, side: C, region: top}}
          - widen
        rules:
          exclusive: [[lift, widen]]
        geometry: {geometry}
        """) + extra


def write_gltf_rig(folder: Path, extra: str = "") -> Path:
    write_gltf(folder / "quad.gltf", MorphMesh(QUAD, QUAD_TRIS, COLORS, {"lift": LIFT, "widen": WIDEN}))
    path = folder / "rig.yaml"
    path.write_text(rig_yaml("{format: gltf, path: quad.gltf}", extra))
    return path


def write_obj_rig(folder: Path) -> Path:
    (folder / "shapes").mkdir(exist_ok=True)
    write_obj(folder / "neutral.obj", QUAD, QUAD_TRIS, COLORS)
    write_obj(folder / "shapes" / "lift.obj", QUAD + LIFT)
    write_obj(folder / "shapes" / "widen.obj", QUAD + WIDEN)
    path = folder / "rig.yaml"
    path.write_text(rig_yaml("{format: obj, neutral: neutral.obj, shapes: 'shapes/{name}.obj'}"))
    return path
