"""Shared code of file-based mappers (mapper.linear, mapper.mlp): input type from the file, hot swap.

The file is read at validation time, so the graph's Expression input is refined to the
file's regressor: wiring it to another regressor fails validation naming both. With
`control_port` set, a local OSC server swaps in another file while the graph runs
(see control.py); the new file must expect the same regressor.
"""

from __future__ import annotations

import logging
import threading
from functools import partial
from pathlib import Path

import numpy as np

from facegraph.engine import Field, Schema
from facegraph.engine.errors import ConfigError, NodeError
from facegraph.engine.files import inside
from facegraph.plugins.preview.guard import is_loopback
from facegraph.values.ports import EXPRESSION

from facegraph.plugins.mappers.base import Mapper, column_index
from facegraph.plugins.mappers.control import ControlServer
from facegraph.plugins.mappers.mapper_files import MapperFile, MapperFileError

log = logging.getLogger("facegraph")

CONTROL_SCHEMA = Schema(   # the live-swap fields every file mapper ends with: `Schema(...) | CONTROL_SCHEMA`
    control_port=Field(int, 0, "local OSC port for live mapper swaps (0 = off)", min=0, max=65535),
    control_host=Field(str, "127.0.0.1", "address the control port binds (keep it local)"),
    control_allow=Field(list, [], "folders (or files) the control port may load from, besides the mapper "
                                  "file's own folder", items=str),
)


class FileMapper(Mapper):
    """A mapper whose mapping comes from a file (`path_key` names the config field)."""

    path_key = "model"

    @classmethod
    def load_file(cls, config, path: str) -> MapperFile:
        raise NotImplementedError

    @classmethod
    def _file(cls, config) -> MapperFile:
        try:
            return cls.load_file(config, getattr(config, cls.path_key))
        except MapperFileError as exc:
            raise ConfigError(exc.field or cls.path_key, str(exc)) from None

    @classmethod
    def check_config(cls, config) -> None:
        cls._file(config)

    @classmethod
    def input_types(cls, config):
        regressor = cls._file(config).regressor
        return {"expression": EXPRESSION.of(regressor) if regressor else EXPRESSION}

    def open(self, ctx):
        super().open(ctx)
        try:
            self._set(self.load_file(self.config, getattr(self.config, self.path_key)))
        except MapperFileError as exc:
            raise NodeError(f"config '{exc.field or self.path_key}': {exc}") from None
        self._lock = threading.Lock()  # one swap at a time; process() never waits on it
        self.control = None
        if self.config.control_port and not is_loopback(self.config.control_host):
            log.warning("node '%s': control_host %s: the mapper's control port listens beyond this machine; anyone "
                        "who reaches port %d can swap the mapper (to files in %s only)", self.id,
                        self.config.control_host, self.config.control_port,
                        ", ".join(str(p) for p in self.allowed))
        if self.config.control_port:
            self.control = ControlServer(self.id, self.config.control_host, self.config.control_port,
                                         self.swap, on_error=lambda exc: ctx.count_error(exc),
                                         calibrator=getattr(self, "calibrate", None))

    @property
    def allowed(self) -> list[Path]:
        """The folders a swap may load from: whoever reaches the control port picks the path."""
        return [Path(getattr(self.config, self.path_key)).parent, *map(Path, self.config.control_allow)]

    def _set(self, mapping: MapperFile) -> None:
        # One tuple, assigned at once: process() sees the old or the new mapping, never a mix.
        self._state = (mapping, mapping.output_names, {})

    def swap(self, path: str) -> str:
        """Load `path` and make it the running mapping; raises (old mapping kept) when it does not fit."""
        if not any(inside(folder, Path(path).resolve()) is not None for folder in self.allowed):
            raise MapperFileError(f"{path}: outside the folders this mapper may load from "
                                  f"({', '.join(str(p) for p in self.allowed)}; control_allow adds one)")
        with self._lock:
            mapping = self.load_file(self.config, path)
            old = self._state[0]
            if mapping.regressor != old.regressor:
                # the words graph validation uses for the same mistake at start-up (engine/graph.py)
                raise MapperFileError(f"{path}: input 'expression': type mismatch: expected "
                                      f"{EXPRESSION.of(mapping.regressor)}, found {EXPRESSION.of(old.regressor)} "
                                      "(the stage 1 this node is wired after)")
            self._set(mapping)
        changed = "" if mapping.output_names == old.output_names else f", outputs now {len(mapping.output_names)} names"
        return f"now mapping with {path} ({mapping.backend}{changed})"

    @property
    def names(self) -> tuple[str, ...]:
        return self._state[1]

    @property
    def mapping(self) -> MapperFile:
        return self._state[0]

    def current(self):
        mapping, names, columns = self._state  # one snapshot: names and mapping always agree
        return names, partial(self._map_with, mapping, columns)

    def _map_with(self, mapping: MapperFile, columns: dict, face) -> np.ndarray:
        if face.names not in columns:  # remember the column order per incoming name tuple
            columns[face.names] = column_index(mapping.input_names, face.names, f"node '{self.id}'")
            self._check_reading(mapping, face)
        idx = columns[face.names]
        values = mapping.run(face.values if idx is None else face.values[idx])
        if not np.all(np.isfinite(values)):
            raise ValueError(f"node '{self.id}': the mapper produced NaN/inf (input has non-finite values?)")
        return values

    def _check_reading(self, mapping: MapperFile, face) -> None:
        """Warn once when the landmarks are read otherwise than the mapper's training renders were."""
        mirrored = face.meta.get("mirrored") if face.meta else None
        if mapping.trained_mirror is None or mirrored is None or bool(mirrored) == mapping.trained_mirror:
            return
        log.warning("node '%s': %s was trained on face mesh readings %s mirror averaging, but the landmarks "
                    "reaching it were read %s it; for the accuracy its report gives, set mirror: %s on the "
                    "landmarks.facemesh node that reads them", self.id, mapping.path,
                    "with" if mapping.trained_mirror else "without", "with" if mirrored else "without",
                    "true" if mapping.trained_mirror else "false")

    def close(self):
        if getattr(self, "control", None) is not None:
            self.control.close()
            self.control = None
