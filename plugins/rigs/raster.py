"""A compiled (numba) z-buffer rasteriser that gives the same pixels as the numpy path in render.py.

    from facegraph.plugins.rigs import raster
    points = camera.project(vertices)                              # (V, 3) float32, x/y pixels (y down), z toward viewer
    normals = raster.vertex_normals(vertices, triangles)           # = Renderer.vertex_normals, bit for bit
    image = raster.shade(points, triangles, vertex_bgr, background, size)   # (size, size, 3) uint8

`shade` replaces `visible_fragments` + the Gouraud step of `Renderer.render_vertices`: one pass over
the triangles in id order fills a z-buffer (nearest wins; `>=` so an exact depth tie goes to the
later, i.e. higher, triangle id, as `visible_fragments` orders it) keeping each pixel's winning
triangle and barycentrics, then one pass over the pixels interpolates the per-vertex colours.

It is not merely "close": every float operation is the one numpy does, in the same precision and
order (float32 edge functions evaluated as affine functions of the pixel's column and row inside the
triangle's clipped bounding box, with the box-origin offset computed in float64 and rounded to
float32 as numpy's type promotion does), so the output is pixel-identical to the numpy path; the
tests in tests/plugins/rigs/test_raster.py check that exactly. No fastmath (it would let LLVM reassociate
or fuse multiply-adds and change the last bit), no threads: one image is one thread, which is
deterministic and what a training worker process wants.

The kernels are compiled on first use and cached on disk (`cache=True`, in __pycache__ beside this
file, or NUMBA_CACHE_DIR), so the compile cost (about a second or two) is paid once per machine;
later processes only load the cached machine code. docs/renderer.md has the measurements.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["shade", "rasterize", "vertex_normals"]


@numba.njit(cache=True, nogil=True)
def _zbuffer(points, triangles, size, tri_buf, l1_buf, l2_buf):   # pragma: no cover - compiled
    """Fill tri_buf (-1 = empty), l1_buf, l2_buf (size*size) with each pixel's nearest fragment."""
    zbuf = np.full(size * size, -np.inf, np.float32)
    half = np.float32(0.5)
    one = np.float32(1.0)
    zero = np.float32(0.0)
    min_area = np.float32(-1e-9)     # numpy compares the float32 area with the Python float as float32
    top = np.float32(size)
    last = np.float32(size - 1)
    for t in range(triangles.shape[0]):
        i0, i1, i2 = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        ax, ay, az = points[i0, 0], points[i0, 1], points[i0, 2]
        bx, by, bz = points[i1, 0], points[i1, 1], points[i1, 2]
        cx, cy, cz = points[i2, 0], points[i2, 1], points[i2, 2]
        area = (bx - ax) * (cy - ay) - (cx - ax) * (by - ay)
        if not area < min_area:       # back face, degenerate, or NaN
            continue
        # Bounding box of pixel centres: clip(ceil(min - 0.5), 0, size) .. clip(floor(max - 0.5), -1, size - 1).
        fx0 = min(max(np.ceil(min(ax, bx, cx) - half), zero), top)
        fx1 = min(max(np.floor(max(ax, bx, cx) - half), -one), last)
        fy0 = min(max(np.ceil(min(ay, by, cy) - half), zero), top)
        fy1 = min(max(np.floor(max(ay, by, cy) - half), -one), last)
        x0, x1, y0, y1 = int(fx0), int(fx1), int(fy0), int(fy1)
        w, h = x1 - x0 + 1, y1 - y0 + 1
        if w <= 0 or h <= 0:
            continue
        inv = one / area
        s_col, s_row = (cy - ay) * inv, -(cx - ax) * inv
        t_col, t_row = -(by - ay) * inv, (bx - ax) * inv
        ox = np.float64(x0) + 0.5 - np.float64(ax)    # numpy: int64 + 0.5 - float32 -> float64
        oy = np.float64(y0) + 0.5 - np.float64(ay)
        s0 = np.float32(np.float64(s_col) * ox + np.float64(s_row) * oy)
        t0 = np.float32(np.float64(t_col) * ox + np.float64(t_row) * oy)
        d0, d1 = bz - az, cz - az
        for row in range(h):
            rowf = np.float32(row)
            s_r, t_r = s_row * rowf, t_row * rowf
            base = (y0 + row) * size + x0
            for col in range(w):
                colf = np.float32(col)
                l1 = s_col * colf + s_r + s0
                l2 = t_col * colf + t_r + t0
                if l1 >= zero and l2 >= zero and l1 + l2 <= one:
                    z = az + l1 * d0 + l2 * d1
                    p = base + col
                    if z >= zbuf[p]:
                        zbuf[p] = z
                        tri_buf[p] = t
                        l1_buf[p] = l1
                        l2_buf[p] = l2
                    elif z != z:
                        # np.maximum.at propagates NaN: such a pixel then has no winner (background).
                        zbuf[p] = z
                        tri_buf[p] = -1


@numba.njit(cache=True, nogil=True)
def _gouraud(triangles, vertex_bgr, background, tri_buf, l1_buf, l2_buf, image):   # pragma: no cover - compiled
    """image (size*size, 3) uint8: c0 + (c1 - c0) l1 + (c2 - c0) l2 rounded, or the background."""
    half = np.float32(0.5)
    zero = np.float32(0.0)
    top = np.float32(255.0)
    for p in range(tri_buf.shape[0]):
        t = tri_buf[p]
        if t < 0:
            for k in range(3):
                image[p, k] = background[k]
            continue
        i0, i1, i2 = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        l1, l2 = l1_buf[p], l2_buf[p]
        for k in range(3):
            c0 = vertex_bgr[i0, k]
            v = c0 + (vertex_bgr[i1, k] - c0) * l1 + (vertex_bgr[i2, k] - c0) * l2 + half
            if not v >= zero:         # also NaN -> 0, as numpy's float->uint8 cast gives on x86
                v = zero
            elif v > top:
                v = top
            image[p, k] = np.uint8(np.int32(v))


@numba.njit(cache=True, nogil=True)
def _normals(vertices, triangles, normals):   # pragma: no cover - compiled
    # Same float32 operations, in the same order, as np.cross + np.add.at + np.linalg.norm.
    for t in range(triangles.shape[0]):
        i0, i1, i2 = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        ax, ay, az = vertices[i1, 0] - vertices[i0, 0], vertices[i1, 1] - vertices[i0, 1], vertices[i1, 2] - vertices[i0, 2]
        bx, by, bz = vertices[i2, 0] - vertices[i0, 0], vertices[i2, 1] - vertices[i0, 1], vertices[i2, 2] - vertices[i0, 2]
        nx, ny, nz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
        for i in (i0, i1, i2):
            normals[i, 0] += nx
            normals[i, 1] += ny
            normals[i, 2] += nz
    tiny = np.float32(1e-12)
    for i in range(normals.shape[0]):
        x, y, z = normals[i, 0], normals[i, 1], normals[i, 2]
        length = max(np.sqrt(x * x + y * y + z * z), tiny)
        normals[i, 0], normals[i, 1], normals[i, 2] = x / length, y / length, z / length


def _inputs(points: np.ndarray, triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    points = np.ascontiguousarray(points, np.float32)
    triangles = np.ascontiguousarray(triangles, np.int32)
    if points.ndim != 2 or points.shape[1] != 3 or triangles.ndim != 2 or triangles.shape[1] != 3:
        raise ValueError(f"points and triangles must be (N, 3); got {points.shape} and {triangles.shape}")
    if len(triangles) and (triangles.min() < 0 or triangles.max() >= len(points)):
        raise ValueError(f"triangle indices must be in [0, {len(points)}); got {triangles.min()}..{triangles.max()}")
    return points, triangles


def _zbuffer_buffers(points: np.ndarray, triangles: np.ndarray, size: int):
    tri_buf = np.full(size * size, -1, np.int32)
    l1_buf = np.zeros(size * size, np.float32)
    l2_buf = np.zeros(size * size, np.float32)
    _zbuffer(points, triangles, size, tri_buf, l1_buf, l2_buf)
    return tri_buf, l1_buf, l2_buf


def rasterize(points: np.ndarray, triangles: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """Like render.rasterize: `tri` (size, size) int32 (-1 = background) and `bary` (size, size, 3) float32."""
    size = int(size)
    points, triangles = _inputs(points, triangles)
    tri_buf, l1, l2 = _zbuffer_buffers(points, triangles, size)
    covered = tri_buf >= 0
    bary = np.zeros((size * size, 3), np.float32)
    bary[covered, 0] = 1.0 - l1[covered] - l2[covered]
    bary[covered, 1] = l1[covered]
    bary[covered, 2] = l2[covered]
    return tri_buf.reshape(size, size), bary.reshape(size, size, 3)


def shade(points: np.ndarray, triangles: np.ndarray, vertex_bgr: np.ndarray, background, size: int) -> np.ndarray:
    """Render projected triangles with Gouraud-interpolated per-vertex colours; (size, size, 3) uint8.

    points (V, 3) float32: x, y in pixels (y down), z in pixels toward the viewer (Camera.project).
    triangles (F, 3) int32. vertex_bgr (V, 3) float32 in 0..255, already shaded (other dtypes are
    converted to float32 first). background (3,) uint8 BGR. Back faces (signed image area >= -1e-9)
    are culled; pixel centres are at +0.5; nearest fragment wins, exact ties to the highest triangle id.
    """
    size = int(size)
    points, triangles = _inputs(points, triangles)
    vertex_bgr = np.ascontiguousarray(vertex_bgr, np.float32)
    if vertex_bgr.shape != points.shape:
        raise ValueError(f"vertex_bgr must be {points.shape} like points; got {vertex_bgr.shape}")
    background = np.ascontiguousarray(np.broadcast_to(np.asarray(background, np.uint8), (3,)))
    tri_buf, l1, l2 = _zbuffer_buffers(points, triangles, size)
    image = np.empty((size * size, 3), np.uint8)
    _gouraud(triangles, vertex_bgr, background, tri_buf, l1, l2, image)
    return image.reshape(size, size, 3)


def vertex_normals(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Area-weighted unit vertex normals (V, 3) float32: the same numbers as Renderer.vertex_normals."""
    vertices, triangles = _inputs(vertices, triangles)
    normals = np.zeros_like(vertices)
    _normals(vertices, triangles, normals)
    return normals
