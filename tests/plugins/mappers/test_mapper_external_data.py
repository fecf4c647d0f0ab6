"""ONNX external data: read only from the mapper's own folder (else one line), never from the working directory."""

from __future__ import annotations

import os

import numpy as np
import onnx
import pytest

from facegraph.plugins.mappers.mapper_files import MapperFileError, load_onnx_mapper
from tests.support.mappers import random_mlp, reference


def point(tensor, location: str) -> None:
    """Make `tensor` an external-data tensor stored at `location` (what onnx writes, set by hand)."""
    tensor.ClearField("raw_data")
    del tensor.external_data[:]
    entry = tensor.external_data.add()
    entry.key, entry.value = "location", location
    tensor.data_location = onnx.TensorProto.EXTERNAL


def external(tmp_path, location: str, data: bytes | None = None):
    """A random mlp whose w1 lives in `location` (relative to the model, as ONNX writes it)."""
    path = tmp_path / "models" / "m.onnx"
    path.parent.mkdir(exist_ok=True)
    arrays = random_mlp(path)
    model = onnx.load(str(path))
    w1 = next(i for i in model.graph.initializer if i.name == "w1")
    raw = onnx.numpy_helper.from_array(arrays["w1"]).raw_data
    point(w1, location)
    target = path.parent / location
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_bytes(raw if data is None else data)
    with open(path, "wb") as f:
        f.write(model.SerializeToString())
    return path, arrays


@pytest.mark.parametrize("backend", ["numpy", "onnxruntime"])
def test_external_data_beside_the_model_is_read_from_there_whatever_the_working_directory(tmp_path, monkeypatch,
                                                                                          backend):
    path, arrays = external(tmp_path, "weights/w1.bin")
    monkeypatch.chdir(tmp_path)                     # ./weights/w1.bin does not exist here
    mapper = load_onnx_mapper(path, backend)
    x = np.linspace(-1, 1, 8, dtype=np.float32)
    np.testing.assert_allclose(mapper.run(x), reference(arrays, x[None])[0], atol=1e-5)


@pytest.mark.parametrize("location", ["../secret.bin", "/etc/hostname", "link/secret.bin"])
def test_external_data_outside_the_models_folder_is_one_line(tmp_path, monkeypatch, location):
    (tmp_path / "secret.bin").write_bytes(os.urandom(8 * 16 * 4))
    path, _ = external(tmp_path, "w1.bin")
    (path.parent / "link").symlink_to(tmp_path, target_is_directory=True)
    model = onnx.load(str(path), load_external_data=False)
    point(next(i for i in model.graph.initializer if i.name == "w1"), location)
    path.write_bytes(model.SerializeToString())
    monkeypatch.chdir(tmp_path)
    with pytest.raises(MapperFileError) as info:
        load_onnx_mapper(path)
    assert f"tensor 'w1': external data {location!r} is outside the mapper's folder" in str(info.value)
    assert "\n" not in str(info.value)


def test_external_data_too_short_is_one_line(tmp_path):
    path, _ = external(tmp_path, "w1.bin", data=b"\0" * 12)
    with pytest.raises(MapperFileError, match="external data 'w1.bin' has 12 bytes, not 0 \\+ 512 for its shape \\[8, 16\\]"):
        load_onnx_mapper(path)
