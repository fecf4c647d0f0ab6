"""`facegraph rig import` against real Blender: a character .blend made here with bpy (facs50's face, its shape
keys and materials) becomes a rig that `rig render` shows moving and `rig train` fits; bad input is one line."""

from __future__ import annotations

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest

from facegraph.plugins.rigs.gltf import read_gltf
from facegraph.plugins.rigs.rig import load_rig
from tests.support import FACS50

FACEGRAPH = [sys.executable, "-m", "facegraph.engine.cli.main"]

BUILD = """
import bpy, json, numpy
bpy.ops.wm.read_factory_settings(use_empty=True)
data = numpy.load(args[0])
names = json.loads(str(data["names"]))

def mesh_object(name, verts, tris):
    mesh = bpy.data.meshes.new(name + "Mesh")
    mesh.from_pydata(verts.tolist(), [], tris.tolist())
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return obj

face = mesh_object("Face", data["positions"], data["triangles"])
palette = [tuple(c) for c in data["palette"]]
for colour in palette:
    material = bpy.data.materials.new(f"m{len(face.data.materials)}")
    material.use_nodes = True
    material.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (*colour, 1.0)
    face.data.materials.append(material)
for polygon, index in zip(face.data.polygons, data["material"].tolist()):
    polygon.material_index = index
face.shape_key_add(name="Basis", from_mix=False)
for i, name in enumerate(names):
    key = face.shape_key_add(name=name, from_mix=False)
    key.data.foreach_set("co", (data["positions"] + data["deltas"][i]).ravel())
plain = mesh_object("Plain", data["positions"][:3], numpy.array([[0, 1, 2]]))
driven = mesh_object("Driven", data["positions"][:3], numpy.array([[0, 1, 2]]))
driven.shape_key_add(name="Basis", from_mix=False); driven.shape_key_add(name="smile", from_mix=False)
driver = driven.data.shape_keys.key_blocks["smile"].driver_add("value").driver
driver.expression = "0.5"
fin = mesh_object("Fin", numpy.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1.0]]),
                  numpy.array([[0, 1, 2], [0, 1, 3], [0, 1, 4]]))
fin.shape_key_add(name="Basis", from_mix=False); fin.shape_key_add(name="bend", from_mix=False)
bpy.ops.wm.save_as_mainfile(filepath=args[1])
"""


@pytest.fixture(scope="module")
def character(bpy_run, tmp_path_factory):
    """facs50 as a Blender user would have it: Z up, looking down -Y, colours as materials, 50 shape keys."""
    mesh = read_gltf(FACS50.parent / "facs50.gltf")
    to_blender = lambda p: np.stack([p[..., 0], -p[..., 2], p[..., 1]], axis=-1)   # glTF (x, y, z) -> (x, -z, y)
    palette, inverse = np.unique(np.round(mesh.colors, 1), axis=0, return_inverse=True)
    folder = tmp_path_factory.mktemp("character")
    names = list(mesh.targets)
    np.savez(folder / "face.npz", positions=to_blender(mesh.positions), triangles=mesh.triangles,
             deltas=np.stack([to_blender(mesh.targets[n]) for n in names]), names=np.array(json.dumps(names)),
             palette=palette, material=inverse.reshape(-1)[mesh.triangles[:, 0]])
    blend = folder / "character.blend"
    bpy_run(BUILD, str(folder / "face.npz"), str(blend))
    return blend, mesh


def facegraph(*args, cwd=None):
    return subprocess.run([*FACEGRAPH, *args], capture_output=True, text=True, cwd=cwd, timeout=900)


def test_a_characters_shape_keys_become_a_rig_that_renders_and_trains(character, tmp_path):
    blend, original = character
    done = facegraph("rig", "import", str(blend), "--object", "Face", "--out", str(tmp_path / "rig"))
    assert done.returncode == 0, done.stderr
    rig = load_rig(tmp_path / "rig" / "rig.yaml")
    geometry = rig.geometry()
    assert list(rig.names) == list(original.targets)                 # every key, in the basis-relative order
    assert np.allclose(geometry.neutral, original.positions, atol=1e-5)   # back in glTF's axes
    assert np.allclose(geometry.deltas[rig.names.index("AU26")], original.targets["AU26"], atol=1e-5)
    assert len(geometry.triangles) == len(original.triangles)
    assert len(np.unique(np.round(geometry.colors, 2), axis=0)) > 2     # the materials' colours, per vertex

    (tmp_path / "open.json").write_text(json.dumps({"AU26": 1.0}))
    for name, extra in (("neutral", []), ("open", ["--weights", str(tmp_path / "open.json")])):
        done = facegraph("rig", "render", str(tmp_path / "rig" / "rig.yaml"), "-o", str(tmp_path / f"{name}.png"), *extra)
        assert done.returncode == 0, done.stderr
    neutral, opened = (cv2.imread(str(tmp_path / f"{n}.png")).astype(int) for n in ("neutral", "open"))
    changed = np.abs(neutral - opened).sum(axis=2) > 30
    rows = np.flatnonzero(changed.any(axis=1))
    assert changed.sum() > 200 and rows.mean() > neutral.shape[0] / 2   # the jaw drops: the lower face changes

    done = facegraph("rig", "train", str(tmp_path / "rig" / "rig.yaml"), "--samples", "300", "--quiet",
                     "--out", str(tmp_path / "mapper.onnx"))
    assert done.returncode == 0, done.stderr[-2000:]
    report = json.loads((tmp_path / "report.json").read_text())
    assert (tmp_path / "mapper.onnx").stat().st_size > 1000 and report


@pytest.mark.parametrize("obj, message", [
    ("Body", "no object 'Body' (mesh objects: Driven, Face, Fin, Plain)"),
    ("Plain", "object 'Plain' has no shape keys besides its basis"),
    ("Driven", "object 'Driven' shape key 'smile' is driven by a driver"),
    ("Fin", "object 'Fin' is non-manifold: 1 edges are shared by more than two faces"),
])
def test_bad_input_is_one_line_naming_the_object_and_key(character, tmp_path, obj, message):
    blend, _ = character
    done = facegraph("rig", "import", str(blend), "--object", obj, "--out", str(tmp_path / "rig"))
    assert done.returncode == 1 and message in done.stderr and "Traceback" not in done.stderr, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
