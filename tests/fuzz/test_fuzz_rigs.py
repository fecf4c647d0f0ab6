"""The rig loaders (rig.yaml, glTF, OBJ) on mutated files: RigError (a FacegraphError) or a rig, nothing else."""

from __future__ import annotations

import json
import shutil

from hypothesis import given, strategies as st

from facegraph.engine.errors import FacegraphError
from facegraph.plugins.rigs.gltf import read_gltf
from facegraph.plugins.rigs.obj import read_obj
from facegraph.plugins.rigs.rig import load_rig

from tests.support import FACS50 as RIG_FILE

from tests.support.fuzz import FUZZ, bounded_memory, edits, mutate, no_hang

FACS50 = RIG_FILE.parent   # the facs50 folder
GLTF = json.loads((FACS50 / "facs50.gltf").read_text())

junk = st.recursive(st.one_of(st.none(), st.booleans(), st.integers(-2**40, 2**40), st.floats(),
                              st.text(max_size=10)),
                    lambda inner: st.one_of(st.lists(inner, max_size=3), st.dictionaries(st.text(max_size=6), inner,
                                                                                         max_size=3)),
                    max_leaves=12)


def loads_or_refuses(load) -> None:
    with no_hang(20.0), bounded_memory(64 << 20):   # the facs50 files are 250 KB
        try:
            load()
        except FacegraphError as exc:
            assert str(exc).strip()


@FUZZ
@given(edits)
def test_rig_yaml_mutated_then_its_geometry(tmp_path_factory, steps):
    folder = tmp_path_factory.mktemp("rig")
    for name in ("facs50.gltf", "facs50.bin"):
        (folder / name).symlink_to(FACS50 / name)
    path = folder / "rig.yaml"
    path.write_text(mutate((FACS50 / "rig.yaml").read_text(), steps), encoding="utf-8")

    def load():
        load_rig(path).geometry()
    loads_or_refuses(load)


def paths(doc, prefix=()):
    """Every (path, value) in a JSON document, to pick one to replace."""
    yield prefix
    if isinstance(doc, dict):
        for key, value in doc.items():
            yield from paths(value, (*prefix, key))
    elif isinstance(doc, list):
        for i, value in enumerate(doc[:6]):   # the first few of long lists (targets, accessors)
            yield from paths(value, (*prefix, i))


PATHS = [p for p in paths(GLTF) if p]


def replaced(doc, path, value):
    doc = json.loads(json.dumps(doc))
    target = doc
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    return doc


@FUZZ
@given(st.lists(st.tuples(st.sampled_from(PATHS), junk), min_size=1, max_size=3))
def test_gltf_with_fields_replaced(tmp_path_factory, changes):
    folder = tmp_path_factory.mktemp("gltf")
    (folder / "facs50.bin").symlink_to(FACS50 / "facs50.bin")
    doc = GLTF
    for path, value in changes:
        try:
            doc = replaced(doc, path, value)
        except (KeyError, IndexError, TypeError):
            pass   # an earlier change removed the parent
    path = folder / "facs50.gltf"
    path.write_text(json.dumps(doc))
    loads_or_refuses(lambda: read_gltf(path))


obj_lines = st.one_of(
    st.builds(lambda *v: "v " + " ".join(v), *[st.sampled_from(["0", "1.5", "-2", "nan", "inf", "1e309", "x", ""])] * 3),
    st.builds(lambda *v: "v " + " ".join(v), *[st.sampled_from(["0", "1", "0.5", "2", "-1"])] * 6),
    st.builds(lambda *f: "f " + " ".join(f), *[st.sampled_from(["1", "2", "3", "4", "-1", "0", "9999999999", "1/2/3",
                                                                 "a", "2//1", ""])] * 4),
    st.sampled_from(["vn 0 0 1", "vt 0 0", "# c", "o x", "g", "usemtl m", "s off", "", "\0"]), st.text(max_size=20))


@FUZZ
@given(st.lists(obj_lines, max_size=30), st.booleans())
def test_obj_text(tmp_path_factory, lines, check_faces):
    path = tmp_path_factory.mktemp("obj") / "mesh.obj"
    path.write_text("\n".join(lines), encoding="utf-8")
    loads_or_refuses(lambda: read_obj(path, check_faces=check_faces))
