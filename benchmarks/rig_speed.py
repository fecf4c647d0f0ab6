"""Renderer ms/image and rig-mapper us/frame, each next to a reference measured in the same run; prints JSON.

    .venv/bin/python benchmarks/rig_speed.py [--frames 200] [--no-dense]

Everything runs on one thread (NUMBA_NUM_THREADS, OPENBLAS/OMP/MKL_NUM_THREADS = 1 unless set):
a training worker renders one image at a time in its own process.

- renderer, per rig at 256x256 and random weights, all paths in the same run:
  `numpy`: the numpy z-buffer (render.visible_fragments, np.add.at vertex normals) = what
  Renderer.render_vertices did before plugins/rigs/raster.py; `numba`: raster.vertex_normals +
  raster.shade, the same projection and per-vertex Lambert shading. Both from deformed vertices
  (projection, normals, shading, raster, Gouraud); `deform_ms` (weights @ deltas) is apart.
  `pixels_differing` / `max_difference` compare the two paths' images over the first frames.
  Rigs: graphs/rigs/facs50 (+ a floor: the same projected triangles flat-filled far-to-near with
  cv2.fillConvexPoly, painter's order, no z-buffer, no shading interpolation), and the dense ICT
  FaceKit scan mesh from shared/rigs/ict-facekit (skipped when absent), one skin colour, framed
  on its `face` part.
  `renderer_render_ms` (facs50): Renderer.render(weights) as the app calls it, whichever path it uses.
- raster_compile: first call of the raster kernels in a fresh process, with an empty numba cache
  (compile) and again with the cache it left (load), plus the time to import numba.
- mapper: a 52 -> 256 -> 50 MLP (the paper's shape; random weights) through mapper.mlp's two
  backends: numpy from the ONNX initializers vs a single-thread onnxruntime session.
"""

from __future__ import annotations

import os

for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from facegraph.plugins.mappers.mapper_files import load_onnx_mapper  # noqa: E402
from facegraph.plugins.rigs import raster  # noqa: E402
from facegraph.plugins.rigs.render import Camera, Renderer, visible_fragments  # noqa: E402
from facegraph.plugins.rigs.mesh import Geometry  # noqa: E402
from facegraph.plugins.rigs.rig import load_rig  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
FACS50 = ROOT / "graphs" / "rigs" / "facs50" / "rig.yaml"
ICT = ROOT.parent / "shared" / "rigs" / "ict-facekit" / "ict_facekit.npz"
SKIN = (0.87, 0.68, 0.57)   # RGB 0..1


def timed(fn, items) -> dict:
    fn(items[0])  # warm-up
    times = []
    for item in items:
        start = time.perf_counter()
        fn(item)
        times.append(time.perf_counter() - start)
    times = np.array(times)
    return {"median": float(np.median(times)), "p95": float(np.percentile(times, 95)), "n": len(times)}


def painter_floor(renderer: Renderer):
    geo = renderer.geometry
    colors = (geo.colors[geo.triangles].mean(axis=1)[:, ::-1] * 255).astype(np.uint8)

    def render(weights):
        points = renderer.camera.project(geo.deformed(weights))
        tri = points[geo.triangles]
        order = np.argsort(tri[:, :, 2].mean(axis=1))
        image = np.full((renderer.size, renderer.size, 3), 127, np.uint8)
        pixels = np.round(tri[:, :, :2] * 16).astype(np.int32)   # 4 fractional bits, like the shift argument
        for t in order:
            cv2.fillConvexPoly(image, pixels[t], colors[t].tolist(), lineType=cv2.LINE_8, shift=4)
        return image

    return render


def mlp_file(path: Path, n_in: int = 52, hidden: int = 256, n_out: int = 50) -> None:
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    rng = np.random.default_rng(0)
    arrays = {"w1": rng.normal(0, 0.1, (n_in, hidden)), "b1": np.zeros(hidden), "w2": rng.normal(0, 0.1, (hidden, n_out)),
              "b2": np.zeros(n_out), "lo": np.array(0.0), "hi": np.array(1.0)}
    inits = [numpy_helper.from_array(a.astype(np.float32), k) for k, a in arrays.items()]
    nodes = [helper.make_node("Gemm", ["x", "w1", "b1"], ["z"]), helper.make_node("LeakyRelu", ["z"], ["h"], alpha=0.01),
             helper.make_node("Gemm", ["h", "w2", "b2"], ["r"]), helper.make_node("Clip", ["r", "lo", "hi"], ["y"])]
    graph = helper.make_graph(nodes, "bench", [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["N", n_in])],
                              [helper.make_tensor_value_info("y", TensorProto.FLOAT, ["N", n_out])], inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    helper.set_model_props(model, {"input_names": json.dumps([f"c{i}" for i in range(n_in)]),
                                   "output_names": json.dumps([f"s{i}" for i in range(n_out)]), "regressor": "bench"})
    onnx.save(model, str(path))


def numpy_path(renderer: Renderer):
    """Renderer.render_vertices as it was before raster.py: visible_fragments + np.add.at normals."""
    geo, size = renderer.geometry, renderer.size
    tris = geo.triangles
    corner_vertex = tris.reshape(-1)

    def render(vertices):
        points = renderer.camera.project(vertices)
        pix, tri, l1, l2 = visible_fragments(points, tris, size)
        v0, v1, v2 = vertices[tris[:, 0]], vertices[tris[:, 1]], vertices[tris[:, 2]]
        normals = np.zeros_like(vertices)
        np.add.at(normals, corner_vertex, np.repeat(np.cross(v1 - v0, v2 - v0), 3, axis=0))
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        shade = np.clip(normals @ renderer.light, 0, 1) * (1 - renderer.ambient) + renderer.ambient
        vertex_rgb = (geo.colors * shade[:, None])[:, ::-1] * 255
        corners = tris[tri]
        c0 = vertex_rgb[corners[:, 0]]
        rgb = c0 + (vertex_rgb[corners[:, 1]] - c0) * l1[:, None] + (vertex_rgb[corners[:, 2]] - c0) * l2[:, None]
        image = np.empty((size * size, 3), np.uint8)
        image[:] = renderer.background
        image[pix] = np.clip(rgb + 0.5, 0, 255).astype(np.uint8)
        return image.reshape(size, size, 3)

    return render


def numba_path(renderer: Renderer):
    """The same render through raster.vertex_normals and raster.shade."""
    geo, size = renderer.geometry, renderer.size

    def render(vertices):
        points = renderer.camera.project(vertices)
        normals = raster.vertex_normals(vertices, geo.triangles)
        shade = np.clip(normals @ renderer.light, 0, 1) * (1 - renderer.ambient) + renderer.ambient
        vertex_bgr = (geo.colors * shade[:, None])[:, ::-1] * 255
        return raster.shade(points, geo.triangles, vertex_bgr, renderer.background, size)

    return render


def ms(stats: dict) -> tuple[float, float]:
    return round(stats["median"] * 1e3, 2), round(stats["p95"] * 1e3, 2)


def compare_paths(renderer: Renderer, weights: list, frames: int) -> dict:
    geo = renderer.geometry
    vertices = [geo.deformed(w) for w in weights]
    old, new = numpy_path(renderer), numba_path(renderer)
    differing, worst = 0, 0
    for v in vertices[:min(frames, 20)]:
        a, b = old(v).astype(np.int16), new(v).astype(np.int16)
        differing += int((a != b).any(axis=2).sum())
        worst = max(worst, int(np.abs(a - b).max()))
    deform = ms(timed(geo.deformed, weights))
    numpy_ms, numba_ms = ms(timed(old, vertices)), ms(timed(new, vertices))
    return {"vertices": len(geo.neutral), "triangles": len(geo.triangles), "size": renderer.size,
            "numpy_ms": numpy_ms[0], "numpy_p95_ms": numpy_ms[1],
            "numba_ms": numba_ms[0], "numba_p95_ms": numba_ms[1],
            "speedup": round(numpy_ms[0] / numba_ms[0], 1),
            "deform_ms": deform[0], "deform_p95_ms": deform[1],
            "compared_images": min(frames, 20), "pixels_differing": differing, "max_difference": worst}


def ict_renderer(path: Path, size: int = 256) -> tuple[Renderer, int]:
    data = np.load(path)
    neutral = data["neutral"].astype(np.float32)
    deltas = data["deltas"].astype(np.float32)   # float16 on disk; converted once
    colors = np.tile(np.asarray(SKIN, np.float32), (len(neutral), 1))
    renderer = Renderer(Geometry(neutral, data["triangles"].astype(np.int32), colors, deltas), size)
    start, end = data["part_ranges"][list(data["part_names"]).index("face")]
    renderer.camera = Camera.framing(neutral[start:end], size)
    return renderer, len(deltas)


COMPILE_PROBE = """
import json, time
start = time.perf_counter()
import numba
imported = time.perf_counter()
import numpy as np
from facegraph.plugins.rigs import raster
points = np.array([[4, 4, 0], [4, 28, 0], [28, 4, 0]], np.float32)
tris = np.array([[0, 1, 2]], np.int32)
ready = time.perf_counter()
raster.vertex_normals(points, tris)
raster.shade(points, tris, np.zeros((3, 3), np.float32), np.zeros(3, np.uint8), 32)
print(json.dumps({"import_numba_s": imported - start, "first_calls_s": time.perf_counter() - ready}))
"""


def compile_cost() -> dict:
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        runs = [json.loads(subprocess.run([sys.executable, "-c", COMPILE_PROBE], env=env, check=True,
                                          capture_output=True, text=True).stdout) for _ in range(2)]
    return {"import_numba_s": round(runs[1]["import_numba_s"], 2),
            "first_calls_empty_cache_s": round(runs[0]["first_calls_s"], 2),
            "first_calls_cached_s": round(runs[1]["first_calls_s"], 3)}


def random_weights(rng, frames: int, shapes: int, active: float) -> list:
    return list(rng.uniform(0, 1, (frames, shapes)).astype(np.float32) * (rng.random((frames, shapes)) < active))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--no-dense", action="store_true", help="skip the dense ICT FaceKit mesh")
    args = parser.parse_args()
    rig = load_rig(FACS50)
    renderer = Renderer.for_rig(rig, 256)
    rng = np.random.default_rng(0)
    weights = random_weights(rng, args.frames, len(rig.names), 0.1)
    ours = timed(renderer.render, weights)
    floor = timed(painter_floor(renderer), weights)
    facs50 = {"rig": rig.name, **compare_paths(renderer, weights, args.frames),
              "renderer_render_ms": ms(ours)[0], "renderer_render_p95_ms": ms(ours)[1],
              "reference_fillpoly_painter_ms": ms(floor)[0]}
    rigs = {"facs50": facs50}
    if not args.no_dense and ICT.exists():
        dense, shapes = ict_renderer(ICT)
        rigs["ict_facekit"] = {"rig": "ict-facekit (face framing, one skin colour)",
                               **compare_paths(dense, random_weights(rng, args.frames, shapes, 0.2), args.frames)}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "mlp.onnx"
        mlp_file(path)
        inputs = list(rng.normal(0, 1, (args.frames * 10, 52)).astype(np.float32))
        numpy_backend = load_onnx_mapper(path, "numpy")
        ort_backend = load_onnx_mapper(path, "onnxruntime")
        agree = float(max(np.abs(numpy_backend.run(x) - ort_backend.run(x)).max() for x in inputs[:50]))
        mapper_numpy = timed(numpy_backend.run, inputs)
        mapper_ort = timed(ort_backend.run, inputs)
    report = {
        "renderer": rigs,
        "raster_compile": compile_cost(),
        "mapper": {"shape": "52-256-50", "numpy_us_per_frame": round(mapper_numpy["median"] * 1e6, 1),
                   "numpy_p95_us": round(mapper_numpy["p95"] * 1e6, 1),
                   "onnxruntime_1thread_us_per_frame": round(mapper_ort["median"] * 1e6, 1),
                   "onnxruntime_p95_us": round(mapper_ort["p95"] * 1e6, 1), "max_abs_difference": agree},
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
