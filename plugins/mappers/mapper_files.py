"""Mapper files: an ONNX rig mapper (from `facegraph rig train`) or a linear matrix file, loaded and checked.

ONNX metadata (onnx metadata_props) that mapper.mlp requires:
  input_names   JSON list of the stage-1 coefficient names, in input order
  output_names  JSON list of the rig's blendshape names, in output order
  regressor     the coefficient set they come from, e.g. mediapipe.blendshapes52
The graph has one float input [N or 1, len(input_names)] and one output [N or 1, len(output_names)].

Inference: backend `numpy` evaluates the graph's initializers directly (Gemm/MatMul/Add/
Relu/LeakyRelu/Clip/Sigmoid, the trainer's 2-layer MLP) — a few microseconds per frame;
`onnxruntime` uses a single-thread session; `auto` takes numpy when every op is supported.

Linear files (.json or .npz, no pickle): `inputs` (names), `outputs` (names), `matrix`
(len(outputs) x len(inputs)), `bias` (len(outputs)), optional `regressor`. y = clamp(M x + b).
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from facegraph.engine.errors import FacegraphError
from facegraph.engine.files import MB, inside, read_limited, read_text_limited, unzip_limited

NUMPY_OPS = {"Gemm", "MatMul", "Add", "Relu", "LeakyRelu", "Clip", "Sigmoid"}
CONTROL_FLOW = {"Loop", "If", "Scan", "SequenceMap"}


MAX_MAPPER_BYTES = 256 * MB   # a mapper is kilobytes to a few MB; a device or FIFO path never ends


class MapperFileError(FacegraphError):
    """A mapper file is unreadable or inconsistent; names the file and what is wrong."""

    field = ""   # the config field at fault when not the file's own ("calibration")


@dataclass(frozen=True)
class MapperFile:
    """A loaded mapping: names in and out, the regressor, and `run(x (n_in,)) -> (n_out,)` float32."""

    path: str
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    regressor: str
    run: Callable[[np.ndarray], np.ndarray]
    backend: str
    # metadata 'mirror' of a `rig train` file: whether its training renders were read with the face
    # mesh's mirror averaging (landmarks.facemesh `mirror`); None when the file does not say
    trained_mirror: bool | None = None


def _names(raw, path: str, key: str) -> tuple[str, ...]:
    try:
        names = json.loads(raw) if isinstance(raw, str) else raw
    except RecursionError:
        raise MapperFileError(f"{path}: {key}: nested too deep to be a list of names") from None
    except json.JSONDecodeError:
        raise MapperFileError(f"{path}: {key}: expected a JSON list of names, found {raw[:60]!r}") from None
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise MapperFileError(f"{path}: {key}: expected a non-empty list of names, found {str(raw)[:60]!r}")
    if len(set(names)) != len(names):
        raise MapperFileError(f"{path}: {key}: names must be unique")
    return tuple(names)


def _dims(value_info) -> list:
    return [d.dim_value if d.HasField("dim_value") else (d.dim_param or "?")
            for d in value_info.type.tensor_type.shape.dim]


def _numpy_program(graph, inits: dict[str, np.ndarray]) -> Callable[[np.ndarray], np.ndarray] | None:
    """Compile the ONNX graph to a list of numpy steps, or None when an op is not supported."""
    from onnx import helper

    steps = []
    for node in graph.node:
        if node.op_type not in NUMPY_OPS:
            return None
        attrs = {a.name: helper.get_attribute_value(a) for a in node.attribute}
        ins, out = list(node.input), node.output[0]
        if node.op_type == "Gemm":
            if attrs.get("transA", 0):
                return None
            b = inits.get(ins[1])
            if b is None:
                return None
            b = (b.T if attrs.get("transB", 0) else b) * attrs.get("alpha", 1.0)
            c = inits.get(ins[2]) * attrs.get("beta", 1.0) if len(ins) > 2 and ins[2] else 0.0
            steps.append((out, ins[0], lambda x, b=np.ascontiguousarray(b, np.float32),
                          c=np.asarray(c, np.float32): x @ b + c))
        elif node.op_type == "MatMul" and ins[1] in inits:
            steps.append((out, ins[0], lambda x, b=inits[ins[1]].astype(np.float32): x @ b))
        elif node.op_type == "Add" and ins[1] in inits:
            steps.append((out, ins[0], lambda x, b=inits[ins[1]].astype(np.float32): x + b))
        elif node.op_type == "Relu":
            steps.append((out, ins[0], lambda x: np.maximum(x, 0)))
        elif node.op_type == "LeakyRelu":
            alpha = np.float32(attrs.get("alpha", 0.01))
            if 0 <= alpha <= 1:  # max(x, a x) is LeakyReLU for 0 <= a <= 1, and cheaper than where()
                steps.append((out, ins[0], lambda x, a=alpha: np.maximum(x, x * a)))
            else:
                steps.append((out, ins[0], lambda x, a=alpha: np.where(x > 0, x, x * a)))
        elif node.op_type == "Sigmoid":
            steps.append((out, ins[0], lambda x: 1 / (1 + np.exp(-x))))
        elif node.op_type == "Clip":
            lo = inits.get(ins[1]) if len(ins) > 1 and ins[1] else attrs.get("min")
            hi = inits.get(ins[2]) if len(ins) > 2 and ins[2] else attrs.get("max")
            if (len(ins) > 1 and ins[1] and lo is None) or (len(ins) > 2 and ins[2] and hi is None):
                return None
            lo = -np.inf if lo is None else np.float32(lo)
            hi = np.inf if hi is None else np.float32(hi)
            steps.append((out, ins[0], lambda x, lo=lo, hi=hi: np.minimum(np.maximum(x, lo), hi)))
        else:
            return None
    # A straight chain only: each step consumes the previous step's output.
    current = graph.input[0].name
    for out, src, _ in steps:
        if src != current:
            return None
        current = out
    if current != graph.output[0].name:
        return None
    functions = [f for _, _, f in steps]

    def run(x: np.ndarray) -> np.ndarray:
        for f in functions:
            x = f(x)
        return x

    return run


def read_onnx(path: str) -> tuple:
    """(ONNX model, the file's bytes), read bounded; MapperFileError naming the file and what is wrong."""
    import onnx

    try:
        raw = read_limited(path, MAX_MAPPER_BYTES, "mapper file")
    except FileNotFoundError:
        raise MapperFileError(f"{path}: no such file") from None
    except OSError as exc:
        raise MapperFileError(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        return onnx.load_from_string(raw), raw
    except Exception as exc:  # onnx raises DecodeError and friends for a corrupt file
        raise MapperFileError(f"{path}: not a readable ONNX model ({type(exc).__name__})") from None


def load_onnx_mapper(path: str | Path, backend: str = "auto") -> MapperFile:
    """Load an ONNX mapper and check its metadata and shapes; MapperFileError on any mismatch."""
    path = str(path)
    return mapper_from_model(read_onnx(path)[0], path, backend)


def embed_external_data(model, path: str) -> None:
    """Read the model's external-data tensors from its own folder (bounded) into the model, or refuse.

    ONNX lets a tensor's bytes live in another file; left alone, numpy_helper and onnxruntime read
    that file relative to the working directory, so a downloaded mapper could send ./secret.bin's
    bytes out as weights. Only a file inside the mapper's folder is read, and at most the file limit.
    """
    tensors = list(model.graph.initializer)
    tensors += [a.t for node in model.graph.node for a in node.attribute if a.HasField("t")]
    folder = Path(path).parent
    for tensor in tensors:
        if tensor.data_location != tensor.EXTERNAL:
            continue
        info = {e.key: e.value for e in tensor.external_data}
        location = info.get("location", "")
        target = inside(folder, location) if location else None
        if target is None:
            raise MapperFileError(f"{path}: tensor '{tensor.name}': external data {location!r} is outside the "
                                  "mapper's folder; a mapper reads external data only from its own folder")
        try:
            data = read_limited(target, MAX_MAPPER_BYTES, "mapper's external data")
            offset, length = int(info.get("offset", 0)), int(info.get("length", len(data)))
        except (OSError, ValueError) as exc:
            raise MapperFileError(f"{path}: tensor '{tensor.name}': external data {location!r}: "
                                  f"{getattr(exc, 'strerror', None) or exc}") from None
        from onnx.helper import tensor_dtype_to_np_dtype

        try:
            wanted = int(np.prod(tensor.dims, dtype=np.int64)) * tensor_dtype_to_np_dtype(tensor.data_type).itemsize
        except (KeyError, TypeError, ValueError):
            wanted = -1
        if "length" not in info:
            length = min(length - offset, wanted) if wanted >= 0 else length - offset
        if offset < 0 or length != wanted or offset + length > len(data):
            raise MapperFileError(f"{path}: tensor '{tensor.name}': external data {location!r} has "
                                  f"{len(data)} bytes, not {offset} + {wanted} for its shape {list(tensor.dims)}")
        tensor.raw_data = data[offset:offset + length]
        tensor.data_location = tensor.DEFAULT
        del tensor.external_data[:]


def initializers(model) -> dict[str, np.ndarray]:
    """The ONNX graph's constants by name."""
    from onnx import numpy_helper

    return {i.name: numpy_helper.to_array(i) for i in model.graph.initializer}


def mapper_from_model(model, path: str, backend: str = "auto", replace: dict | None = None) -> MapperFile:
    """A loaded ONNX mapper's checks and runner; `replace` swaps initializers by name first (a calibration)."""
    from onnx import numpy_helper

    embed_external_data(model, path)
    if replace:
        for init in model.graph.initializer:
            if init.name in replace:
                init.CopyFrom(numpy_helper.from_array(np.asarray(replace[init.name], np.float32), init.name))
    meta = {p.key: p.value for p in model.metadata_props}
    for key in ("input_names", "output_names", "regressor"):
        if key not in meta:
            raise MapperFileError(f"{path}: metadata has no '{key}' (found: {', '.join(meta) or 'none'}); "
                                  "export it with `facegraph rig train`")
    inputs = _names(meta["input_names"], path, "metadata 'input_names'")
    outputs = _names(meta["output_names"], path, "metadata 'output_names'")
    graph = model.graph
    inits = initializers(model)
    real_inputs = [i for i in graph.input if i.name not in inits]
    if len(real_inputs) != 1 or len(graph.output) != 1:
        raise MapperFileError(f"{path}: expected 1 input and 1 output, found {len(real_inputs)} and {len(graph.output)}")
    in_dims, out_dims = _dims(real_inputs[0]), _dims(graph.output[0])
    if len(in_dims) != 2 or in_dims[1] != len(inputs):
        raise MapperFileError(f"{path}: input shape {in_dims} does not match {len(inputs)} input_names "
                              f"(expected [N, {len(inputs)}])")
    if len(out_dims) != 2 or out_dims[1] != len(outputs):
        raise MapperFileError(f"{path}: output shape {out_dims} does not match {len(outputs)} output_names "
                              f"(expected [N, {len(outputs)}])")
    loops = sorted({n.op_type for n in graph.node if n.op_type in CONTROL_FLOW or
                    any(a.HasField("g") or len(a.graphs) for a in n.attribute)})
    if loops:   # a Loop of 10^12 iterations hung validation, and a control port's thread for good
        raise MapperFileError(f"{path}: op {loops[0]}: a mapper may not hold control flow or subgraphs "
                              "(a stage-2 mapper is a fixed chain of layers)")
    program = _numpy_program(graph, inits) if backend in ("auto", "numpy") else None
    if backend == "numpy" and program is None:
        raise MapperFileError(f"{path}: backend numpy supports only a chain of {', '.join(sorted(NUMPY_OPS))}")
    if program is not None:
        def run(x: np.ndarray) -> np.ndarray:
            return program(x[None, :])[0].astype(np.float32, copy=False)
        chosen = "numpy"
    else:
        import onnxruntime as ort

        options = ort.SessionOptions()
        options.intra_op_num_threads = 1
        options.inter_op_num_threads = 1
        try:
            session = ort.InferenceSession(model.SerializeToString(), options, providers=["CPUExecutionProvider"])
        except Exception as exc:  # onnxruntime's own error types: a model it cannot run
            raise MapperFileError(f"{path}: onnxruntime cannot run this model: {str(exc).splitlines()[0]}") from None
        in_name, out_name = real_inputs[0].name, graph.output[0].name

        def run(x: np.ndarray) -> np.ndarray:
            return session.run([out_name], {in_name: x[None, :]})[0][0]
        chosen = "onnxruntime"
    try:
        probe = run(np.zeros(len(inputs), np.float32))
    except Exception as exc:   # onnxruntime's Fail/RuntimeException (a Reshape that cannot be), numpy's shape errors
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0][:300]
        raise MapperFileError(f"{path}: the model fails on a zero input: {first}") from None
    if probe.shape != (len(outputs),):
        raise MapperFileError(f"{path}: the model produces {probe.shape}, expected ({len(outputs)},)")
    mirror = {"true": True, "false": False}.get(meta.get("mirror", ""))
    return MapperFile(path, inputs, outputs, meta["regressor"], run, chosen, mirror)


def load_linear(path: str | Path, clamp: bool = True) -> MapperFile:
    """Load a linear mapping (.json or .npz); MapperFileError when a key is missing or shapes disagree."""
    path = str(path)
    try:
        if path.endswith(".npz"):
            raw_bytes = read_limited(path, MAX_MAPPER_BYTES, "mapper file")
            unzip_limited(raw_bytes, MAX_MAPPER_BYTES, "mapper file").close()   # what it inflates to, first
            with np.load(io.BytesIO(raw_bytes), allow_pickle=False) as data:
                raw = {k: data[k] for k in data.files}
            raw = {k: (v.tolist() if k in ("inputs", "outputs") else v) for k, v in raw.items()}
            if "regressor" in raw:
                raw["regressor"] = str(raw["regressor"])
        else:
            raw = json.loads(read_text_limited(path, MAX_MAPPER_BYTES, "mapper file"))
    except FileNotFoundError:
        raise MapperFileError(f"{path}: no such file") from None
    except RecursionError:
        raise MapperFileError(f"{path}: not a readable linear mapper file (JSON nested too deep)") from None
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise MapperFileError(f"{path}: not a readable linear mapper file ({exc})") from None
    if not isinstance(raw, dict):
        raise MapperFileError(f"{path}: expected an object with inputs, outputs, matrix, bias")
    for key in ("inputs", "outputs", "matrix"):
        if key not in raw:
            raise MapperFileError(f"{path}: missing '{key}'")
    inputs, outputs = _names(raw["inputs"], path, "'inputs'"), _names(raw["outputs"], path, "'outputs'")
    try:
        matrix = np.asarray(raw["matrix"], np.float32)
        bias = np.asarray(raw.get("bias", np.zeros(len(outputs))), np.float32)
    except (TypeError, ValueError):
        raise MapperFileError(f"{path}: 'matrix' and 'bias' must be numbers") from None
    if matrix.shape != (len(outputs), len(inputs)):
        raise MapperFileError(f"{path}: 'matrix' is {matrix.shape}, expected ({len(outputs)}, {len(inputs)}) "
                              "(outputs x inputs)")
    if bias.shape != (len(outputs),):
        raise MapperFileError(f"{path}: 'bias' has shape {bias.shape}, expected ({len(outputs)},)")
    if not (np.all(np.isfinite(matrix)) and np.all(np.isfinite(bias))):
        raise MapperFileError(f"{path}: 'matrix'/'bias' contain NaN or infinite values")
    regressor = raw.get("regressor", "")
    if not isinstance(regressor, str):
        raise MapperFileError(f"{path}: 'regressor' must be a string")
    if clamp:
        def run(x):
            return np.clip(matrix @ x + bias, 0.0, 1.0)
    else:
        def run(x):
            return matrix @ x + bias
    return MapperFile(path, inputs, outputs, regressor, run, "numpy")


_cache: dict[tuple, MapperFile] = {}


def cached(loader: Callable[..., MapperFile], path: str, *args) -> MapperFile:
    """Load once per (file, mtime, size, options): graph validation and open() both need the file."""
    try:
        st = os.stat(path)
    except OSError:
        return loader(path, *args)  # let the loader word the error
    key = (loader.__name__, os.path.abspath(path), st.st_mtime_ns, st.st_size, args)
    if key not in _cache:
        _cache[key] = loader(path, *args)
    return _cache[key]
