"""mapper.linear: weights = clamp(matrix @ coefficients + bias), the matrix and bias from a file."""

from __future__ import annotations

from facegraph.engine import Field, Schema

from facegraph.plugins.mappers.file_mapper import CONTROL_SCHEMA, FileMapper
from facegraph.plugins.mappers.mapper_files import cached, load_linear


class LinearMapper(FileMapper):
    """Maps coefficients to rig weights with a matrix and bias from a .json/.npz file, then clamps to [0, 1].

    File keys: inputs (coefficient names), outputs (rig names), matrix (outputs x inputs),
    bias, optional regressor (then the input only accepts that regressor's Expression).
    """

    type_name = "mapper.linear"
    path_key = "path"
    config_schema = (Schema(path=Field(str, doc="the .json or .npz file (relative to the working directory)",
                                       file="read"))
                     | FileMapper.config_schema
                     | Schema(clamp=Field(bool, True, "clamp outputs to [0, 1]"))
                     | CONTROL_SCHEMA)

    @classmethod
    def load_file(cls, config, path):
        return cached(load_linear, path, config.clamp)
