"""Constants and small helpers several test modules share (fixtures live in conftest.py; test modules import nothing from each other)."""

from __future__ import annotations

import socket
import textwrap
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
FACS50 = REPO / "graphs" / "rigs" / "facs50" / "rig.yaml"


def facs50_geometry(folder: Path) -> None:
    """Copy facs50's glTF and buffer into `folder`: a rig file written there reads geometry from its own folder
    only (rigs are confined, docs/security.md), so an edited copy of facs50's rig.yaml needs them beside it."""
    import shutil

    for name in ("facs50.gltf", "facs50.bin"):
        shutil.copy(FACS50.parent / name, folder / name)


def make_plugin_dist(root: Path, dist_name: str, module: str, body: str, entry_name: str) -> None:
    """A real installed distribution (dist-info + module) that importlib.metadata discovers under `root`."""
    (root / f"{module}.py").write_text(textwrap.dedent(body))
    info = root / f"{dist_name}-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist_name}\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(f"[facegraph]\n{entry_name} = {module}\n")


def free_port(kind: int = socket.SOCK_DGRAM) -> int:
    """A port nothing listens on right now (127.0.0.1; UDP unless `kind` says otherwise)."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


ARKIT = ["eyeBlinkLeft", "eyeLookDownLeft", "eyeLookInLeft", "eyeLookOutLeft", "eyeLookUpLeft", "eyeSquintLeft",
         "eyeWideLeft", "eyeBlinkRight", "eyeLookDownRight", "eyeLookInRight", "eyeLookOutRight", "eyeLookUpRight",
         "eyeSquintRight", "eyeWideRight", "jawForward", "jawLeft", "jawRight", "jawOpen", "mouthClose",
         "mouthFunnel", "mouthPucker", "mouthLeft", "mouthRight", "mouthSmileLeft", "mouthSmileRight",
         "mouthFrownLeft", "mouthFrownRight", "mouthDimpleLeft", "mouthDimpleRight", "mouthStretchLeft",
         "mouthStretchRight", "mouthRollLower", "mouthRollUpper", "mouthShrugLower", "mouthShrugUpper",
         "mouthPressLeft", "mouthPressRight", "mouthLowerDownLeft", "mouthLowerDownRight", "mouthUpperUpLeft",
         "mouthUpperUpRight", "browDownLeft", "browDownRight", "browInnerUp", "browOuterUpLeft",
         "browOuterUpRight", "cheekPuff", "cheekSquintLeft", "cheekSquintRight", "noseSneerLeft",
         "noseSneerRight", "tongueOut"]


def rotate(q, v):
    """v rotated by the unit quaternion q = (x, y, z, w): v + 2w(u x v) + 2u x (u x v)."""
    u, s = np.array(q[:3], np.float64), float(q[3])
    v = np.asarray(v, np.float64)
    return v + 2 * s * np.cross(u, v) + 2 * np.cross(u, np.cross(u, v))
