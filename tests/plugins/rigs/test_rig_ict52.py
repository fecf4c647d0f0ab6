"""The ict52 sample rig (ICT FaceKit): files, data fidelity, sparse targets, rules, a face the tracker
finds, and rigs whose data cannot be rendered refused with the file and element named."""

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from facegraph.plugins.rigs.gltf import read_gltf, write_gltf
from facegraph.plugins.rigs.obj import read_obj
from facegraph.plugins.rigs.render import Renderer
from facegraph.plugins.rigs.rig import RigError, load_rig
from facegraph.plugins.training.sampling import sample_weights
from tests.support import REPO
from tests.support.face import model_ready

FOLDER = REPO / "graphs" / "rigs" / "ict52"
NPZ = Path("/work/shared/rigs/ict-facekit/ict_facekit.npz")   # the source data (not in the repository)
OPPOSING = [("jawLeft", "jawRight"), ("mouthLeft", "mouthRight"), ("mouthPucker", "mouthClose"),
            ("mouthPress_L", "jawOpen"), ("mouthPress_R", "jawOpen"), ("eyeLookOut_L", "eyeLookOut_R")] + [
    (f"{a}_{s}", f"{b}_{s}") for s in "LR" for a, b in (
        ("mouthSmile", "mouthFrown"), ("eyeBlink", "eyeWide"), ("eyeLookUp", "eyeLookDown"),
        ("eyeLookIn", "eyeLookOut"), ("browDown", "browInnerUp"), ("browDown", "browOuterUp"))]


@pytest.fixture(scope="module")
def ict52():
    rig = load_rig(FOLDER / "rig.yaml")
    return rig, rig.geometry()


def test_rig_file_loads_53_named_shapes_with_arkit_hints(ict52):
    rig, geo = ict52
    assert rig.name == "ict52" and len(rig.names) == 53 and rig.names[0] == "browDown_L"
    assert rig.shape("eyeBlink_L").arkit == ("eyeBlinkLeft",) and rig.shape("eyeBlink_L").side == "L"
    assert rig.shape("browInnerUp_R").arkit == ("browInnerUp",) and rig.shape("cheekPuff_L").arkit == ("cheekPuff",)
    assert rig.shape("jawOpen").arkit == ("jawOpen",) and rig.shape("jawOpen").au == 26
    assert all(s.arkit for s in rig.shapes)
    v = len(geo.neutral)
    assert geo.deltas.shape == (53, v, 3) and geo.colors.shape == (v, 3) and geo.triangles.max() < v
    assert 10_000 < v < 24_591 and rig.landmarks.scheme == "multipie68" and len(rig.landmarks.vertices) == 68


def test_committed_files_are_small_and_carry_the_mit_notice():
    sizes = {p.name: p.stat().st_size for p in FOLDER.iterdir() if p.is_file()}
    assert {"rig.yaml", "ict52.gltf", "ict52.bin", "LICENSE", "README.md", "generate.py"} <= set(sizes)
    # the rig's own files; the trained mapper beside them (1,434 x 256 first layer: 1.5 MB) is not the rig
    rig_files = {name: size for name, size in sizes.items() if name not in ("mapper.onnx", "report.json")}
    assert sum(rig_files.values()) <= 5_000_000, rig_files
    assert sizes.get("mapper.onnx", 0) <= 2_000_000
    notice = (FOLDER / "LICENSE").read_text()
    assert "MIT License" in notice and "USC Institute for Creative Technologies" in notice
    assert "ICT FaceKit" in (FOLDER / "README.md").read_text()


@pytest.mark.skipif(not NPZ.exists(), reason=f"source data {NPZ} not here")
def test_geometry_matches_the_source_data(ict52):
    rig, geo = ict52
    data = np.load(NPZ)
    assert list(rig.names) == [str(n) for n in data["names"]]
    ids = np.asarray(rig.landmarks.vertices)
    src = data["landmarks_multipie68"]
    np.testing.assert_array_equal(geo.neutral[ids], data["neutral"][src])
    # Every vertex that is not a new one on the cut outline is a source vertex, moved like it (up to
    # the 1e-4 cm storage threshold); eyeLook shapes also turn the eyeballs (added by generate.py).
    index = {p.tobytes(): i for i, p in enumerate(data["neutral"])}
    pairs = [(k, index[p.tobytes()]) for k, p in enumerate(geo.neutral) if p.tobytes() in index]
    assert len(pairs) > 0.95 * len(geo.neutral)
    mine, theirs = (np.array(x) for x in zip(*pairs))
    source = data["deltas"][:, theirs].astype(np.float32)
    skin_shapes = [i for i, n in enumerate(rig.names) if not n.startswith("eyeLook")]
    diff = np.abs(geo.deltas[skin_shapes][:, mine] - source[skin_shapes])
    assert diff.max() < 1e-4
    parts = dict(zip(data["part_names"], data["part_ranges"]))
    lo, hi = parts["face"]
    face = (theirs >= lo) & (theirs < hi)
    looks = [i for i, n in enumerate(rig.names) if n.startswith("eyeLook")]
    assert np.abs(geo.deltas[looks][:, mine[face]] - source[looks][:, face]).max() < 1e-4   # lids as in the data


def test_targets_are_stored_sparse_and_read_back_like_the_dense_deltas(ict52, tmp_path):
    rig, geo = ict52
    doc = json.loads((FOLDER / "ict52.gltf").read_text())
    targets = doc["meshes"][0]["primitives"][0]["targets"]
    assert len(targets) == 53
    moving = (np.abs(geo.deltas).max(axis=2) > 0).sum(axis=1)
    for target, count in zip(targets, moving):
        accessor = doc["accessors"][target["POSITION"]]
        if count * 14 < len(geo.neutral) * 12:      # sparse is smaller: uint16 index + 3 floats
            assert "bufferView" not in accessor and accessor["sparse"]["count"] == count
            assert accessor["sparse"]["indices"]["componentType"] == 5123   # uint16: 15k vertices fit
        else:                                       # jaw shapes move nearly every vertex: dense
            assert "sparse" not in accessor and accessor["count"] == len(geo.neutral)
    assert sum("sparse" in doc["accessors"][t["POSITION"]] for t in targets) >= 45
    # Round trip: write the loaded geometry (compact, sparse) and read it again: the same arrays.
    from facegraph.plugins.rigs.gltf import MorphMesh

    write_gltf(tmp_path / "copy.gltf", MorphMesh(geo.neutral, geo.triangles, geo.colors,
                                                  dict(zip(rig.names, geo.deltas))), compact=True)
    back = read_gltf(tmp_path / "copy.gltf")
    np.testing.assert_array_equal(back.positions, geo.neutral)
    np.testing.assert_array_equal(back.triangles, geo.triangles)
    np.testing.assert_array_equal(np.stack([back.targets[n] for n in rig.names]), geo.deltas)
    np.testing.assert_allclose(back.colors, geo.colors, atol=0.5 / 255 + 1e-7)   # uint8 colours


def test_deformation_equals_the_dense_sum_on_both_paths(ict52):
    rig, geo = ict52
    rng = np.random.default_rng(0)
    few = sample_weights(rig.names, rig.rules, 5, seed=1).weights           # <= 6 active: active rows
    many = rng.uniform(0, 1, (3, len(rig.names))).astype(np.float32)         # all active: full product
    for w in [*few, *many, np.zeros(len(rig.names), np.float32)]:
        expected = geo.neutral.astype(np.float64) + np.tensordot(w.astype(np.float64), geo.deltas, 1)
        got = geo.deformed(w)
        assert got.dtype == np.float32 and got.shape == geo.neutral.shape
        np.testing.assert_allclose(got, expected, atol=2e-5)
    with pytest.raises(ValueError, match="expected 53 weights"):
        geo.deformed(np.zeros(52))


def test_rules_reject_the_opposing_pairs(ict52):
    rig, _ = ict52
    for a, b in OPPOSING:
        w = np.zeros(len(rig.names), np.float32)
        w[rig.names.index(a)] = 0.5
        assert not rig.violations(w), a
        w[rig.names.index(b)] = 0.5
        assert rig.violations(w), (a, b)
    samples = sample_weights(rig.names, rig.rules, 300, seed=2, threshold=rig.threshold).weights
    assert not any(rig.violations(w) for w in samples)
    ok = np.zeros(len(rig.names), np.float32)
    ok[[rig.names.index(n) for n in ("jawOpen", "mouthClose", "eyeBlink_L", "browInnerUp_L")]] = 0.7
    assert not rig.violations(ok)    # mouthClose belongs with jawOpen


def test_renders_fill_the_frame_with_the_face_and_have_no_holes(ict52):
    rig, geo = ict52
    renderer = Renderer.for_rig(rig, 128)
    for w in [np.zeros(len(rig.names)), *sample_weights(rig.names, rig.rules, 4, seed=3).weights]:
        image = renderer.render(w)
        background = np.all(image == renderer.background, axis=2).astype(np.uint8)
        count, labels = cv2.connectedComponents(background, connectivity=4)
        border = set(np.unique(np.r_[labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
        assert set(range(1, count)) <= border, "background shows through the face"
        assert 0.35 < 1 - background.mean() < 0.75      # the face, not a small head in a big frame
    points = renderer.camera.project(geo.neutral)[:, :2]
    assert np.ptp(points[:, 1]) > 0.75 * 128            # framed on the face: forehead to chin


@pytest.fixture(scope="module")
def tracker():
    model_ready()
    from facegraph.plugins.face.mediapipe.pipeline import FaceLandmarker

    return FaceLandmarker(threads=1, tracking=False, pose=False)


def test_tracker_finds_the_face_and_reads_jaw_blink_and_smile(ict52, tracker):
    from facegraph.values.arkit import NAMES

    rig, _ = ict52
    renderer = Renderer.for_rig(rig, 256)

    def scores(weights):
        faces = tracker.process(renderer.render(weights))
        return dict(zip(NAMES, faces[0].blendshapes.tolist())) if faces else None

    neutral = scores(np.zeros(len(rig.names)))
    assert neutral is not None
    for shape, coefficient, rise in (("jawOpen", "jawOpen", 0.4), ("eyeBlink_L", "eyeBlinkLeft", 0.2),
                                     ("mouthSmile_R", "mouthSmileRight", 0.3), ("eyeLookIn_L", "eyeLookInLeft", 0.3)):
        moved = scores(np.eye(len(rig.names))[rig.names.index(shape)])
        assert moved is not None and moved[coefficient] - neutral[coefficient] > rise, (shape, coefficient)
    for w in sample_weights(rig.names, rig.rules, 8, seed=4).weights:
        assert scores(w) is not None


# --- rigs whose data cannot be rendered --------------------------------------------------------
def _broken_copy(tmp_path: Path, edit_mesh=None, edit_doc=None) -> Path:
    """A copy of ict52 with its mesh and/or glTF JSON edited."""
    mesh = read_gltf(FOLDER / "ict52.gltf")
    if edit_mesh:
        edit_mesh(mesh)
    write_gltf(tmp_path / "ict52.gltf", mesh, name="ict52", compact=True)
    if edit_doc:
        doc = json.loads((tmp_path / "ict52.gltf").read_text())
        edit_doc(doc)
        (tmp_path / "ict52.gltf").write_text(json.dumps(doc))
    (tmp_path / "rig.yaml").write_text((FOLDER / "rig.yaml").read_text())
    return tmp_path / "rig.yaml"


def _nan_vertex(mesh):
    mesh.positions[100, 1] = np.nan


def _repeated_corner(mesh):
    mesh.triangles[7, 2] = mesh.triangles[7, 0]


def _coincident_corners(mesh):
    a, b, _ = mesh.triangles[7]
    mesh.positions[b] = mesh.positions[a]


def _one_more_vertex(doc):
    target = doc["meshes"][0]["primitives"][0]["targets"][10]      # eyeBlink_L (sparse)
    doc["accessors"][target["POSITION"]]["count"] += 1


@pytest.mark.parametrize("edit_mesh, edit_doc, message", [
    (_nan_vertex, None, r"ict52.gltf: accessors\[0\]: contains NaN or infinite values"),
    (_repeated_corner, None, r"ict52.gltf: meshes\[0\].primitives\[0\]: triangle 7 \(vertices \d+, \d+, \d+\) is "
                             r"degenerate: a repeated vertex \(1 of \d+ triangles\)"),
    (_coincident_corners, None, r"ict52.gltf: meshes\[0\].primitives\[0\]: triangle \d+ .* is degenerate: zero area"),
    (None, _one_more_vertex, r"ict52.gltf: meshes\[0\].primitives\[0\]: morph target 'eyeBlink_L' has \d+ positions "
                             r"for \d+ vertices"),
])
def test_unrenderable_rig_data_is_refused_naming_file_and_element(tmp_path, edit_mesh, edit_doc, message):
    rig = load_rig(_broken_copy(tmp_path, edit_mesh, edit_doc))
    with pytest.raises(RigError, match=message) as info:
        rig.geometry()
    assert "\n" not in str(info.value) and str(tmp_path) in str(info.value)


def test_obj_neutral_with_a_degenerate_face_names_the_line_but_shapes_may_flatten_faces(tmp_path):
    (tmp_path / "n.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 2 4\n")
    with pytest.raises(RigError, match=r"n.obj:6: face: triangle 1 \(vertices 1, 2, 4\) is degenerate: zero area"):
        read_obj(tmp_path / "n.obj")
    (tmp_path / "r.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 2\n")
    with pytest.raises(RigError, match=r"r.obj:4: face: .* a repeated vertex"):
        read_obj(tmp_path / "r.obj")
    (tmp_path / "s.obj").write_text("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n")   # a shape: the lid closed flat
    assert read_obj(tmp_path / "s.obj", check_faces=False)[0].shape == (3, 3)


def test_gltf_without_triangles_is_refused(tmp_path):
    from facegraph.plugins.rigs.gltf import MorphMesh

    write_gltf(tmp_path / "m.gltf", MorphMesh(np.eye(3, dtype=np.float32), np.zeros((0, 3), np.int32), None, {}))
    with pytest.raises(RigError, match=r"m.gltf: meshes\[0\]: no triangles"):
        read_gltf(tmp_path / "m.gltf")
