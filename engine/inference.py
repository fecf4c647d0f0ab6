"""One small inference interface over LiteRT (`.tflite`), OpenVINO (`.tflite`) and onnxruntime (`.onnx`).

    model = load_model(path_or_bytes, threads=1)     # backend picked from the suffix
    model.inputs[0].shape, model.outputs[0].shape    # TensorInfo(name, shape, dtype)
    outputs = model.run(array, ...)                  # positional inputs -> list of arrays

Output order is the model's own order (for LiteRT that is the interpreter's output order,
which is MediaPipe's tensor order; OpenVINO's TFLite reader keeps the same order). OpenVINO
runs the same .tflite files (read by its TFLite frontend, no conversion) and is the faster
CPU runtime for some of them (plugins/face/mediapipe/bundle.py PREFERRED_BACKEND). A Model is not re-entrant: LiteRT interpreters share
buffers between calls, so use one Model per thread. `threads=0` means the runtime's
default (all cores). A file the runtime cannot read raises ModelLoadError (a NodeError:
one line for the user).
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from facegraph.engine.errors import NodeError


class ModelLoadError(NodeError):
    """A model file cannot be loaded by its runtime."""


@dataclass(frozen=True)
class TensorInfo:
    """Name, shape (None or -1 for a dynamic dimension) and numpy dtype of one tensor."""

    name: str
    shape: tuple
    dtype: np.dtype


class Model(Protocol):
    inputs: list[TensorInfo]
    outputs: list[TensorInfo]

    def run(self, *arrays: np.ndarray) -> list[np.ndarray]: ...


_first_litert = threading.Lock()
_litert_logged = False


@contextlib.contextmanager
def _quiet_first_interpreter():
    """Hide the "INFO: Created TensorFlow Lite XNNPACK delegate" line LiteRT's C++ logger prints
    once per process on stderr (no API turns it off); later interpreters log nothing anyway."""
    global _litert_logged
    with _first_litert:
        if _litert_logged:
            yield
            return
        _litert_logged = True
        try:
            sys.stderr.flush()
            saved = os.dup(2)
        except (OSError, ValueError):  # no real stderr (embedded, captured): nothing to hide
            yield
            return
        try:
            with open(os.devnull, "w") as null:
                os.dup2(null.fileno(), 2)
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)


class LiteRtModel:
    """A `.tflite` model on LiteRT's interpreter (XNNPACK on CPU)."""

    def __init__(self, content: bytes, threads: int = 1, label: str = "model", batch: int = 1):
        from ai_edge_litert.interpreter import Interpreter

        try:
            with _quiet_first_interpreter():
                self._it = Interpreter(model_content=content, num_threads=threads if threads > 0 else None)
                if batch > 1:   # several inputs in one call (the face mesh's two mirror readings)
                    first = self._it.get_input_details()[0]
                    self._it.resize_tensor_input(first["index"], [batch, *first["shape"][1:]])
                self._it.allocate_tensors()
        except (ValueError, RuntimeError) as exc:
            raise ModelLoadError(f"{label}: not a loadable TFLite model: {exc}") from None
        self._in = self._it.get_input_details()
        self._out = self._it.get_output_details()
        self.inputs = [TensorInfo(d["name"], tuple(int(x) for x in d["shape"]), np.dtype(d["dtype"]))
                       for d in self._in]
        self.outputs = [TensorInfo(d["name"], tuple(int(x) for x in d["shape"]), np.dtype(d["dtype"]))
                        for d in self._out]

    def run(self, *arrays: np.ndarray) -> list[np.ndarray]:
        it = self._it
        for detail, array in zip(self._in, arrays):
            it.set_tensor(detail["index"], np.ascontiguousarray(array, dtype=detail["dtype"]))
        it.invoke()
        # get_tensor copies: the next invoke may overwrite the interpreter's buffers
        return [it.get_tensor(detail["index"]) for detail in self._out]


class OpenVinoModel:
    """A `.tflite` model compiled by OpenVINO for the CPU, in fp32 (the same numbers as LiteRT's
    to ~1e-6; OpenVINO's default bf16 on AMX CPUs moved landmarks by 0.5 % of the eye distance)."""

    def __init__(self, content: bytes, threads: int = 1, label: str = "model"):
        if not openvino_available():
            raise ModelLoadError(f"{label}: backend 'openvino' needs the openvino package "
                                 f"(pip install facegraph[openvino]), or use backend litert")
        import openvino as ov

        self._tensor = ov.Tensor   # imported once, not per frame
        core, model = _openvino_read(content, label)
        # no CPU pinning: OpenVINO would pin every process's inference thread to the same first core,
        # so two training workers (or a graph next to another job) would share one core
        settings = {"PERFORMANCE_HINT": "LATENCY", "INFERENCE_PRECISION_HINT": "f32", "ENABLE_CPU_PINNING": False}
        if threads > 0:
            settings["INFERENCE_NUM_THREADS"] = threads
        cache = _openvino_cache_dir()
        if cache is not None:
            settings["CACHE_DIR"] = str(cache)   # compiled blobs: the next start skips most of the compile
        try:
            with _ov_lock:
                compiled = core.compile_model(model, "CPU", settings)
            self._request = compiled.create_infer_request()
        except RuntimeError as exc:
            raise ModelLoadError(f"{label}: OpenVINO cannot compile it: {_last_line(exc)}") from None
        self.inputs = [TensorInfo(i.any_name, tuple(i.shape), np.dtype(i.element_type.to_dtype()))
                       for i in compiled.inputs]
        self.outputs = [TensorInfo(o.any_name, tuple(o.shape), np.dtype(o.element_type.to_dtype()))
                        for o in compiled.outputs]

    def run(self, *arrays: np.ndarray) -> list[np.ndarray]:
        request = self._request
        # the tensors share these arrays' memory without owning it: keep them alive through infer()
        feed = [np.ascontiguousarray(array, dtype=info.dtype) for info, array in zip(self.inputs, arrays)]
        for i, array in enumerate(feed):
            request.set_input_tensor(i, self._tensor(array, shared_memory=True))
        request.infer()
        # copies: the next infer overwrites the request's output buffers
        return [request.get_output_tensor(i).data.copy() for i in range(len(self.outputs))]


_ov_lock = threading.Lock()
_ov_state: dict = {}   # "core": the process's ov.Core; sha256 of a .tflite -> its read ov.Model


def _openvino_read(content: bytes, label: str):
    """(core, model) for `content`, read once per process (the TFLite reader takes ~0.3 s)."""
    import hashlib

    import openvino as ov

    key = hashlib.sha256(content).hexdigest()
    with _ov_lock:
        core = _ov_state.get("core")
        if core is None:
            core = _ov_state["core"] = ov.Core()
        model = _ov_state.get(key)
        if model is None:
            # the TFLite frontend reads only from a path; the file can go once the model is read
            # (closed before reading: Windows cannot open a file twice)
            fd, name = tempfile.mkstemp(suffix=".tflite")
            try:
                with os.fdopen(fd, "wb") as file:
                    file.write(content)
                model = core.read_model(name)
                # a dynamic batch dimension (e.g. [?, 256, 256, 3]) becomes 1, as LiteRT allocates it
                model.reshape({i.any_name: [d.get_length() if d.is_static else 1 for d in i.get_partial_shape()]
                               for i in model.inputs})
            except RuntimeError as exc:
                raise ModelLoadError(f"{label}: OpenVINO cannot read it as a TFLite model: {_last_line(exc)}") from None
            finally:
                os.unlink(name)
            _ov_state[key] = model
    return core, model


def _last_line(exc: Exception) -> str:
    """OpenVINO's messages are a stack of "Exception from src/...": the last line says what."""
    lines = [line.strip() for line in str(exc).strip().splitlines() if line.strip()]
    return lines[-1] if lines else type(exc).__name__


def _openvino_cache_dir() -> Path | None:
    """OpenVINO's compiled-model cache beside the model store, or None when it cannot be made."""
    from facegraph.engine.models import home

    folder = home().parent / "openvino-cache"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return folder


def openvino_available() -> bool:
    """True when the openvino package imports (it is an optional speed-up, not a requirement)."""
    try:
        import openvino  # noqa: F401
    except ImportError:
        return False
    return True


_ORT_TYPES = {"tensor(float)": np.float32, "tensor(double)": np.float64, "tensor(uint8)": np.uint8,
              "tensor(int64)": np.int64, "tensor(int32)": np.int32, "tensor(float16)": np.float16}


class OnnxModel:
    """An `.onnx` model on onnxruntime's CPU provider."""

    def __init__(self, source: str | bytes, threads: int = 1, label: str = "model"):
        import onnxruntime as ort

        options = ort.SessionOptions()
        options.intra_op_num_threads = max(0, threads)  # 0 = onnxruntime's default
        options.inter_op_num_threads = 1
        options.log_severity_level = 3
        try:
            self._session = ort.InferenceSession(source, options, providers=["CPUExecutionProvider"])
        except Exception as exc:  # onnxruntime raises its own exception types for bad files
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise ModelLoadError(f"{label}: not a loadable ONNX model: {first}") from None

        def info(arg):
            shape = tuple(d if isinstance(d, int) else None for d in arg.shape)
            return TensorInfo(arg.name, shape, np.dtype(_ORT_TYPES.get(arg.type, np.float32)))

        self.inputs = [info(a) for a in self._session.get_inputs()]
        self.outputs = [info(a) for a in self._session.get_outputs()]

    def run(self, *arrays: np.ndarray) -> list[np.ndarray]:
        feed = {t.name: np.ascontiguousarray(a, dtype=t.dtype) for t, a in zip(self.inputs, arrays)}
        return self._session.run(None, feed)


def load_model(source: str | Path | bytes, threads: int = 1, backend: str | None = None,
               label: str | None = None, batch: int = 1) -> Model:
    """Load a model from a path or bytes; `backend` 'litert', 'openvino' or 'onnx' (default: from the suffix).
    `batch` > 1 (LiteRT only) resizes the first input's leading dimension to take that many at once."""
    if isinstance(source, (str, Path)):
        path = Path(source)
        label = label or str(path)
        if backend is None:
            backend = "onnx" if path.suffix.lower() == ".onnx" else "litert"
        try:
            content = path.read_bytes()
        except OSError as exc:
            raise ModelLoadError(f"{label}: cannot read: {exc.strerror}") from None
    else:
        content = source
        label = label or "model"
        if backend is None:
            # TFLite flatbuffers carry the identifier 'TFL3' at byte 4
            backend = "litert" if content[4:8] == b"TFL3" else "onnx"
    if backend == "litert":
        return LiteRtModel(content, threads, label, batch)
    if batch > 1:
        raise ValueError(f"batch {batch}: only the litert backend resizes a model's batch here")
    if backend == "openvino":
        return OpenVinoModel(content, threads, label)
    if backend == "onnx":
        return OnnxModel(content, threads, label)
    raise ValueError(f"unknown inference backend {backend!r} (expected litert, openvino or onnx)")


def shape_matches(expected: tuple, found: tuple) -> bool:
    """True when `found` fits `expected`; None or -1 in either matches any size."""
    if len(expected) != len(found):
        return False
    return all(e in (None, -1) or f in (None, -1) or e == f for e, f in zip(expected, found))
