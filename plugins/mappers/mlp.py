"""mapper.mlp: a trained rig mapper (ONNX from `facegraph rig train`): coefficients -> rig weights."""

from __future__ import annotations

import logging
from types import SimpleNamespace

from facegraph.engine import Field, Schema
from facegraph.plugins.calibration.store import check_name

from facegraph.plugins.mappers.file_mapper import CONTROL_SCHEMA, FileMapper
from facegraph.plugins.mappers.mapper_files import MapperFile, MapperFileError, cached, load_onnx_mapper

log = logging.getLogger("facegraph")


class MlpMapper(FileMapper):
    """Maps stage-1 coefficients to a rig's weights with a trained ONNX network (the paper's stage 2).

    The file's metadata names the input coefficients, their regressor and the rig's shapes
    (see plugins/mappers/mapper_files.py); the input port only accepts that regressor's Expression.
    Coefficients are matched by name, so their order may differ from the training order.
    """

    type_name = "mapper.mlp"
    path_key = "model"
    config_schema = (Schema(model=Field(str, doc="path of the ONNX mapper file (relative to the working directory)",
                                        file="read"))
                     | FileMapper.config_schema
                     | Schema(backend=Field(str, "auto", "numpy (from the initializers), onnxruntime (1 thread), or auto",
                                            choices=("auto", "numpy", "onnxruntime")),
                              calibration=Field(str, "", "a performer's calibration of this mapper (`facegraph "
                                                         "calibrate GRAPH --name NAME`), from the calibration store",
                                                check=lambda v: check_name(v) if v else None),
                              dir=Field(str, "", "calibrations folder; default: calibrations/ under the user's data dir"))
                     | CONTROL_SCHEMA)

    @classmethod
    def load_file(cls, config, path) -> MapperFile:
        if not config.calibration:
            return cached(load_onnx_mapper, path, config.backend)
        from facegraph.plugins.mappers.calibration import load_calibrated

        return load_calibrated(path, config.calibration, config.dir, config.backend)

    def swap(self, path: str) -> str:
        """As FileMapper.swap; a file the calibration was not fitted for is loaded uncalibrated (said so)."""
        try:
            return super().swap(path)
        except MapperFileError as exc:
            if not self.config.calibration or "was fitted for another mapper" not in str(exc):
                raise
        plain = SimpleNamespace(**{**vars(self.config), "calibration": ""})
        with self._lock:
            self._set(self.load_file(plain, path))
        return f"now mapping with {path}, uncalibrated (calibration '{self.config.calibration}' is for another mapper)"

    def calibrate(self, name: str) -> str:
        """Apply performer `name`'s saved calibration to the running file (the old mapping kept on failure)."""
        problem = check_name(name)
        if problem:
            raise MapperFileError(f"calibration: {problem}")
        config = SimpleNamespace(**{**vars(self.config), "calibration": name})
        with self._lock:
            mapping = self.load_file(config, self.mapping.path)
            self._set(mapping)
            self.config = config
        return f"now mapping with {mapping.path}, calibrated to '{name}'"
