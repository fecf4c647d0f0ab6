"""Paths from outside are read only when they are regular files under a size limit (no /dev/zero, FIFOs)."""

from __future__ import annotations

import os
import sys
import threading

import pytest

from facegraph.engine.errors import FacegraphError, GraphError
from facegraph.engine.files import FileLimitError, read_limited

fifo_only = pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this OS")


def test_a_regular_file_under_the_limit_reads_whole(tmp_path):
    (tmp_path / "a").write_bytes(b"x" * 100)
    assert read_limited(tmp_path / "a", 100) == b"x" * 100
    with pytest.raises(FileLimitError, match="101 bytes, over the 100-byte limit for a graph file"):
        (tmp_path / "b").write_bytes(b"x" * 101)
        read_limited(tmp_path / "b", 100, "graph file")
    with pytest.raises(FileLimitError, match="a folder"):
        read_limited(tmp_path, 100)
    with pytest.raises(FileNotFoundError):
        read_limited(tmp_path / "none", 100)


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="no /dev/zero")
def test_dev_zero_is_refused_at_once():
    with pytest.raises(FileLimitError, match="not a regular file"):
        read_limited("/dev/zero", 1 << 20)


@fifo_only
def test_a_fifo_is_refused_without_blocking(tmp_path):
    path = tmp_path / "pipe"
    os.mkfifo(path)
    done = []
    thread = threading.Thread(target=lambda: done.append(pytest.raises(FileLimitError, read_limited, path, 100)),
                              daemon=True)   # a regression would block here forever: do not hang the run
    thread.start()
    thread.join(5)
    assert done, "reading a FIFO blocked"


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="no /dev/zero")
@pytest.mark.parametrize("kind", ["graph", "rig", "onnx", "json", "calibration"])
def test_every_loader_refuses_dev_zero_in_one_line(kind, tmp_path):
    from facegraph.engine.spec import load_spec
    from facegraph.plugins.calibration import store as calibration_store
    from facegraph.plugins.mappers.mapper_files import MapperFileError, load_linear, load_onnx_mapper
    from facegraph.plugins.rigs.rig import load_rig

    zero = "/dev/zero"
    error, load = {"graph": (GraphError, lambda: load_spec(zero)),
                   "rig": (FacegraphError, lambda: load_rig(zero)),
                   "onnx": (MapperFileError, lambda: load_onnx_mapper(zero)),
                   "json": (MapperFileError, lambda: load_linear(zero)),
                   "calibration": (calibration_store.CalibrationFileError,
                                   lambda: calibration_store.load(tmp_path, "zero"))}[kind]
    if kind == "calibration":
        os.symlink(zero, tmp_path / "zero.json")       # a calibration is read by name from its folder
    with pytest.raises(error, match="not a regular file"):
        load()


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="no /dev/zero")
def test_a_rig_whose_obj_shape_is_dev_zero_is_refused(tmp_path):
    from facegraph.plugins.rigs.rig import load_rig

    (tmp_path / "n.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    os.symlink("/dev/zero", tmp_path / "jaw.obj")
    (tmp_path / "rig.yaml").write_text("name: r\nblendshapes: [jaw]\n"
                                       "geometry: {format: obj, neutral: n.obj, shapes: '{name}.obj'}\n")
    with pytest.raises(FacegraphError, match="'jaw.obj' points outside the rig folder"):   # a symlink out
        load_rig(tmp_path / "rig.yaml")
    os.unlink(tmp_path / "jaw.obj")
    os.mkfifo(tmp_path / "jaw.obj")                  # inside the folder, but never ends
    rig = load_rig(tmp_path / "rig.yaml")
    with pytest.raises(FacegraphError, match="jaw.obj.*not a regular file"):
        rig.geometry()
