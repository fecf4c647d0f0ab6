"""mapper.mlp: a trained rig mapper (ONNX from `facegraph rig train`): coefficients -> rig weights."""

from __future__ import annotations

from facegraph.engine import Field, Schema

from .file_mapper import CONTROL_SCHEMA, FileMapper
from .files import cached, load_onnx_mapper


class MlpMapper(FileMapper):
    """Maps stage-1 coefficients to a rig's weights with a trained ONNX network (the paper's stage 2).

    The file's metadata names the input coefficients, their regressor and the rig's shapes
    (see plugins/mappers/files.py); the input port only accepts that regressor's Expression.
    Coefficients are matched by name, so their order may differ from the training order.
    """

    type_name = "mapper.mlp"
    path_key = "model"
    config_schema = (Schema(model=Field(str, doc="path of the ONNX mapper file (relative to the working directory)",
                                        file="read"))
                     | FileMapper.config_schema
                     | Schema(backend=Field(str, "auto", "numpy (from the initializers), onnxruntime (1 thread), or auto",
                                            choices=("auto", "numpy", "onnxruntime")))
                     | CONTROL_SCHEMA)

    @classmethod
    def load_file(cls, config, path):
        return cached(load_onnx_mapper, path, config.backend)
