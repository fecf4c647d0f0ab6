"""Constants and small helpers several test modules share; the helpers of one area are the modules beside this one
(tests.support.face, .filters, .mappers, .zmq, ...). Fixtures live in conftest.py files, fake peers in tests/fakes/;
test modules import nothing from each other (tests/test_layout.py)."""

from __future__ import annotations

import socket
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
FACS50 = REPO / "graphs" / "rigs" / "facs50" / "rig.yaml"
FACEGRAPH = Path(sys.executable).with_name("facegraph")   # the installed console script


def start_facegraph(*args, **popen) -> subprocess.Popen:
    """`facegraph ARGS...` as a child process, for a test that signals, kills or reads it while it runs; stdout and
    stderr are text pipes unless `popen` (subprocess.Popen's keywords: cwd, stdout, ...) says otherwise.
    (conftest.run_facegraph runs it to the end.)"""
    options = {"stdout": subprocess.PIPE, "stderr": subprocess.PIPE, "text": True, **popen}
    return subprocess.Popen([str(FACEGRAPH), *map(str, args)], **options)


def write_graph_file(path: Path, nodes: list[dict], mode: str = "offline") -> Path:
    """A graph file of `nodes` at `path`, for a `facegraph` child process (in-process runs take the dict itself)."""
    import yaml

    path.write_text(yaml.safe_dump({"version": 1, "mode": mode, "nodes": nodes}, sort_keys=False))
    return path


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


def finished(run, timeout: float = 20.0):
    """Wait until a graph running in the background (engine/testing.py's Running) ends by itself (its sources
    ran out, a peer's end message); its RunResult."""
    run.thread.join(timeout)
    assert not run.thread.is_alive(), f"the graph did not end within {timeout} s"
    return run.result
