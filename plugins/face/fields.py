"""Config fields shared by the face nodes."""

from __future__ import annotations

from facegraph.engine import Field

from facegraph.plugins.face.mediapipe.bundle import BACKENDS, MODEL_NAME


def model_field() -> Field:
    return Field(str, "", "path of a face_landmarker.task bundle; empty = the model store's "
                          "mediapipe-face-landmarker (installed on first use)", file="read",
                 store_model=MODEL_NAME)


def threads_field(default: int = 1) -> Field:
    return Field(int, default, "inference threads; 0 = one per core", min=0, max=64)


def backend_field() -> Field:
    return Field(str, "auto", "inference runtime: auto (the faster installed one for this model), "
                              "litert or openvino", choices=BACKENDS)


def inference_fields(threads: int = 1) -> dict[str, Field]:
    """threads, backend and model: the fields of every node that runs the MediaPipe bundle's models."""
    return {"threads": threads_field(threads), "backend": backend_field(), "model": model_field()}


def onnx_signature(path: str) -> tuple[list[tuple], list[tuple]]:
    """(input shapes, output shapes) of an ONNX file, read without running it; None = dynamic."""
    import onnx

    model = onnx.load(path, load_external_data=False)
    initializers = {init.name for init in model.graph.initializer}

    def shapes(values):
        return [tuple(d.dim_value if d.HasField("dim_value") else None for d in v.type.tensor_type.shape.dim)
                for v in values if v.name not in initializers]

    return shapes(model.graph.input), shapes(model.graph.output)


def check_onnx_model(path: str, expected_in: tuple, expected_out: tuple, what: str) -> None:
    """ConfigError on field 'model' unless the file exists and has one input/output of these shapes."""
    import os

    from facegraph.engine import ConfigError
    from facegraph.engine.inference import shape_matches

    if not path:
        raise ConfigError("model", f"expected the path of {what} ONNX file, found ''")
    if not os.path.isfile(path):
        raise ConfigError("model", f"no such file {path} (expected {what} ONNX file)")
    try:
        inputs, outputs = onnx_signature(path)
    except Exception as exc:  # onnx raises DecodeError and friends for a file that is not ONNX
        raise ConfigError("model", f"{path} is not a readable ONNX model: {type(exc).__name__}") from None

    def show(shape):
        return "x".join("?" if d is None else str(d) for d in shape)

    if len(inputs) != 1 or not shape_matches(expected_in, inputs[0]):
        raise ConfigError("model", f"{path}: expected one input of shape {show(expected_in)}, "
                                   f"found {', '.join(show(s) for s in inputs) or 'none'}")
    if not outputs or not shape_matches(expected_out, outputs[0]):
        raise ConfigError("model", f"{path}: expected an output of shape {show(expected_out)}, "
                                   f"found {', '.join(show(s) for s in outputs) or 'none'}")


def running_mode_field() -> Field:
    return Field(str, "auto", "image: every frame an unrelated still (no tracking, smoothing or state across "
                              "frames); video: a stream; auto: image when every upstream source emits stills "
                              "(source.image), else video", choices=("auto", "image", "video"))


def resolve_running_mode(config, ctx) -> str:
    """The node's effective running mode: its config, or the graph's (ctx.running_mode) for auto."""
    mode = getattr(config, "running_mode", "auto")
    return getattr(ctx, "running_mode", "video") if mode == "auto" else mode
