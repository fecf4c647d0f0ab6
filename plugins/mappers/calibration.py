"""A performer's mapper calibration: saved beside the neutral in the calibration store, applied on load.

`<calibrations>/<name>.mapper.json` holds the adaptation (adapt.py: the neutral's reading and the
prompted shapes' rows of G) and the identity of the mapper file it was fitted for: its SHA-256,
rig, coefficient set and shapes. `mapper.mlp calibration: NAME` loads it and replaces the file's
solve constants; a calibration of another mapper is refused in one line, since its rows mean
nothing to another solve. The store is the one of plugins/calibration/store.py (same
folder, same name rules), so `me.json` (the regressor's neutral) and `me.mapper.json` travel together.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from pathlib import Path

import numpy as np

from facegraph.engine.files import MB, read_text_limited
from facegraph.plugins.calibration.store import CalibrationFileError, calibrations_dir, check_name, write_atomic

from facegraph.plugins.mappers.adapt import Adaptation, TrainedSolve, calibrated_constants
from facegraph.plugins.mappers.mapper_files import MapperFile, MapperFileError, embed_external_data, initializers, mapper_from_model, read_onnx

FORMAT = "facegraph.mapper-calibration"
VERSION = 1


class CalibrationError(MapperFileError):
    """The performer's calibration is missing, malformed or of another mapper."""

    field = "calibration"


def calibration_file(folder: Path, name: str) -> Path:
    return folder / f"{name}.mapper.json"


def read_model(path: str):
    """(ONNX model, its bytes' SHA-256) of a mapper file; MapperFileError as load_onnx_mapper words it."""
    model, raw = read_onnx(path)
    embed_external_data(model, path)
    return model, hashlib.sha256(raw).hexdigest()


def identity(model, digest: str) -> dict:
    meta = {p.key: p.value for p in model.metadata_props}
    return {"sha256": digest, "rig": meta.get("rig", ""), "regressor": meta.get("regressor", ""),
            "shapes": json.loads(meta.get("output_names", "[]"))}


def trained_solve(model, path: str) -> TrainedSolve:
    meta = {p.key: p.value for p in model.metadata_props}
    try:
        pull = float(meta["solve_pull"]) if "solve_pull" in meta else None
        return TrainedSolve.from_initializers(initializers(model), pull)
    except ValueError as exc:
        raise MapperFileError(f"{path}: {exc}") from None


def save(folder: Path, name: str, mapper_path: str, ident: dict, adaptation: Adaptation, seconds: float = 0.0) -> Path:
    """Write `<name>.mapper.json` atomically (a half-written file never replaces a good one)."""
    problem = check_name(name)
    if problem:
        raise CalibrationFileError(f"calibration name: {problem}")
    shapes = ident["shapes"]
    data = {"format": FORMAT, "version": VERSION, "name": name,
            "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "mapper": {"file": Path(mapper_path).name, **ident}, "fit_s": round(seconds, 3),
            "poses": adaptation.report,
            "neutral": [float(v) for v in adaptation.neutral],
            "directions": {shapes[k]: [float(v) for v in row] for k, row in sorted(adaptation.directions.items())}}
    return write_atomic(calibration_file(folder, name), data, indent=None)


def _numbers(value, count: int) -> np.ndarray | None:
    if (isinstance(value, list) and len(value) == count
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)):
        return np.asarray(value, np.float64)
    return None


def load(folder: Path, name: str, ident: dict, mapper_path: str) -> Adaptation:
    """Read `<name>.mapper.json` for the mapper of identity `ident`; CalibrationFileError with a one-line reason."""
    path = calibration_file(folder, name)
    try:
        data = json.loads(read_text_limited(path, 16 * MB, "mapper calibration"))
    except FileNotFoundError:
        raise CalibrationFileError(f"no mapper calibration '{name}' ({path}): run `facegraph calibrate GRAPH "
                                   f"--name {name}` first") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CalibrationFileError(f"mapper calibration {path} is unreadable: {exc}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CalibrationFileError(f"{path} is not a facegraph mapper calibration (expected \"format\": \"{FORMAT}\")")
    saved = data.get("mapper") if isinstance(data.get("mapper"), dict) else {}
    if saved.get("sha256") != ident["sha256"]:
        raise CalibrationFileError(
            f"calibration '{name}' was fitted for another mapper ({saved.get('file', '?')} of rig "
            f"{saved.get('rig', '?')}, {str(saved.get('sha256', '?'))[:12]}), not {mapper_path} "
            f"({ident['sha256'][:12]}): calibrate again with this mapper")
    shapes = ident["shapes"]
    neutral = _numbers(data.get("neutral"), len(shapes))
    directions = data.get("directions")
    if neutral is None or not isinstance(directions, dict):
        raise CalibrationFileError(f"{path}: expected 'neutral' ({len(shapes)} finite numbers) and 'directions'")
    rows = {}
    for shape, row in directions.items():
        values = _numbers(row, len(shapes))
        if shape not in shapes or values is None:
            raise CalibrationFileError(f"{path}: directions: '{shape}' is not a shape of {mapper_path} with "
                                       f"{len(shapes)} finite numbers")
        rows[shapes.index(shape)] = values
    return Adaptation(neutral, rows, list(data.get("poses") or []))


def load_calibrated(path: str, name: str, folder: str = "", backend: str = "auto") -> MapperFile:
    """The mapper file with performer `name`'s calibration applied (MapperFileError naming what is wrong)."""
    problem = check_name(name)
    if problem:
        raise CalibrationError(problem)
    model, digest = read_model(path)
    ident = identity(model, digest)
    solve = trained_solve(model, path)
    try:
        adaptation = load(calibrations_dir(folder), name, ident, path)
    except CalibrationFileError as exc:
        raise CalibrationError(str(exc)) from None
    return mapper_from_model(model, path, backend, calibrated_constants(solve, adaptation))
