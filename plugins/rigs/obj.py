"""Wavefront OBJ blendshape sets: a neutral mesh plus one OBJ per shape with the same vertices.

Reads `v x y z [r g b]` (the common vertex-colour extension) and `f` lines (`a`, `a/b`,
`a//c`, `a/b/c`, negative indices; polygons are fan-triangulated); everything else (vt,
vn, usemtl, groups) is ignored. A shape file's vertex count must match the neutral's; its
faces are not needed. Malformed files (and degenerate triangles of a neutral) raise RigError
naming file and line.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from facegraph.engine.files import MB, read_text_limited

from facegraph.plugins.rigs.mesh import RigError, degenerate_triangles


MAX_OBJ_VERTICES = 1_000_000   # ict52's face is 14k vertices; a full-body scan is a few 100k


def read_obj(path: str | Path, check_faces: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(positions (V, 3), triangles (F, 3), colours (V, 3) or None when no vertex has colours).

    `check_faces`: refuse degenerate triangles (a repeated vertex, zero area); off for shape files,
    whose faces are not used (a shape may flatten a triangle, e.g. a closed lid).
    """
    path = Path(path)
    try:
        text = read_text_limited(path, 1024 * MB, "OBJ file")
    except OSError as exc:
        raise RigError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise RigError(f"{path}: not a text OBJ file") from None
    vertex_lines = text.count("\nv ") + text.startswith("v ")
    if vertex_lines > MAX_OBJ_VERTICES:   # counted before parsing: 2 M vertices took 736 MB and 37 s
        raise RigError(f"{path}: {vertex_lines:,} vertices, over the limit of {MAX_OBJ_VERTICES:,} for a face rig")
    verts: list[list[float]] = []
    colors: list[list[float] | None] = []
    faces: list[list[int]] = []
    face_lines: list[int] = []   # the line of each triangle
    for lineno, line in enumerate(text.splitlines(), 1):
        parts = line.split()
        if not parts or parts[0].startswith("#"):
            continue
        if parts[0] == "v":
            try:
                nums = [float(x) for x in parts[1:]]
            except ValueError:
                raise RigError(f"{path}:{lineno}: vertex: expected numbers, found {line.strip()!r}") from None
            if len(nums) not in (3, 4, 6, 7) or not np.all(np.isfinite(nums)):
                raise RigError(f"{path}:{lineno}: vertex: expected 'v x y z [r g b]' with finite numbers, "
                               f"found {line.strip()!r}")
            verts.append(nums[:3])
            colors.append(nums[3:6] if len(nums) >= 6 else None)
        elif parts[0] == "f":
            if len(parts) < 4:
                raise RigError(f"{path}:{lineno}: face: expected at least 3 vertices, found {line.strip()!r}")
            poly = []
            for ref in parts[1:]:
                try:
                    k = int(ref.split("/")[0])
                except ValueError:
                    raise RigError(f"{path}:{lineno}: face: bad vertex reference {ref!r}") from None
                k = k - 1 if k > 0 else len(verts) + k
                if not 0 <= k < len(verts):
                    raise RigError(f"{path}:{lineno}: face: vertex {ref} does not exist "
                                   f"({len(verts)} vertices defined so far)")
                poly.append(k)
            faces.extend([poly[0], poly[i], poly[i + 1]] for i in range(1, len(poly) - 1))
            face_lines.extend([lineno] * (len(poly) - 2))
    if not verts:
        raise RigError(f"{path}: no vertices ('v' lines) found")
    have = [c is not None for c in colors]
    cols = None
    if any(have):
        cols = np.array([c if c is not None else [0.8, 0.8, 0.8] for c in colors], np.float32)
    positions, triangles = np.array(verts, np.float32), np.array(faces, np.int32).reshape(-1, 3)
    bad = degenerate_triangles(positions, triangles) if check_faces else None
    if bad:
        k, why, count = bad
        corners = ", ".join(str(i + 1) for i in triangles[k])   # 1-based, as in the file
        raise RigError(f"{path}:{face_lines[k]}: face: triangle {k} (vertices {corners}) is degenerate: {why} "
                       f"({count} of {len(triangles)} triangles)")
    return positions, triangles, cols


def write_obj(path: str | Path, positions: np.ndarray, triangles: np.ndarray | None = None,
              colors: np.ndarray | None = None) -> None:
    """Write vertices (with colours when given) and, when given, triangles (1-based)."""
    lines = ["# written by facegraph"]
    for i, p in enumerate(np.asarray(positions, np.float64)):
        row = f"v {p[0]:.6f} {p[1]:.6f} {p[2]:.6f}"
        if colors is not None:
            c = colors[i]
            row += f" {c[0]:.4f} {c[1]:.4f} {c[2]:.4f}"
        lines.append(row)
    for t in np.asarray(triangles if triangles is not None else np.zeros((0, 3), int)):
        lines.append(f"f {t[0] + 1} {t[1] + 1} {t[2] + 1}")
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")
