"""Saved neutral calibrations: JSON files named `<name>.json` in a calibrations folder.

The folder is `calibrations/` under the user's data directory (`$XDG_DATA_HOME/facegraph`,
`~/.local/share/facegraph` on Linux, `~/Library/Application Support/facegraph` on macOS,
`%APPDATA%/facegraph` on Windows), or `$FACEGRAPH_DATA_DIR/calibrations` when that is set;
a node's `dir` config overrides both. Names are plain file stems (letters, digits, `-_.`).
"""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from facegraph.engine.files import MB, read_text_limited
from facegraph.engine.user_dirs import platform_dir

FORMAT = "facegraph.calibration"
VERSION = 1
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,99}$")


class CalibrationFileError(Exception):
    """A calibration file is missing, unreadable or malformed (the message says which)."""


def check_name(name: str) -> str | None:
    """An error message when `name` is not a safe calibration name, else None."""
    if not _NAME.fullmatch(name):
        return f"expected a name of letters, digits, '-', '_' or '.' (no folders), found {name!r}"
    return None


def user_data_dir() -> Path:
    """facegraph's per-user data folder (see the module docstring)."""
    override = os.environ.get("FACEGRAPH_DATA_DIR")
    if override:
        return Path(override)
    return platform_dir("data")


def calibrations_dir(override: str = "") -> Path:
    return Path(override).expanduser() if override else user_data_dir() / "calibrations"


@dataclass(frozen=True)
class Calibration:
    """Per-name neutral values and the maximum observed while capturing."""

    name: str
    names: tuple[str, ...]
    neutral: tuple[float, ...]
    maximum: tuple[float, ...]
    frames: int = 0
    stream: str = ""

    def to_json(self) -> dict:
        return {"format": FORMAT, "version": VERSION, "name": self.name, "stream": self.stream,
                "frames": self.frames, "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                "names": list(self.names), "neutral": list(self.neutral), "max": list(self.maximum)}


def calibration_path(folder: Path, name: str) -> Path:
    return folder / f"{name}.json"


def write_atomic(path: Path, data: dict, indent: int | None = 1) -> Path:
    """Write `data` as JSON to `path` atomically (a half-written file never replaces a good one)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(data, f, indent=indent)
            f.write("\n")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def save(calibration: Calibration, folder: Path) -> Path:
    """Write `<folder>/<name>.json` atomically; returns the path."""
    return write_atomic(calibration_path(folder, calibration.name), calibration.to_json())


def load(folder: Path, name: str) -> Calibration:
    """Read `<folder>/<name>.json`; raises CalibrationFileError with a one-line reason."""
    path = calibration_path(folder, name)
    try:
        data = json.loads(read_text_limited(path, 16 * MB, "calibration file"))
    except FileNotFoundError:
        raise CalibrationFileError(f"no saved calibration '{name}' ({path})") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CalibrationFileError(f"calibration file {path} is unreadable: {exc}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CalibrationFileError(f"{path} is not a facegraph calibration (expected \"format\": \"{FORMAT}\")")
    names, neutral, maximum = data.get("names"), data.get("neutral"), data.get("max")
    if not (isinstance(names, list) and all(isinstance(n, str) for n in names)
            and isinstance(neutral, list) and isinstance(maximum, list)
            and len(neutral) == len(names) == len(maximum)
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                    for v in neutral + maximum)):
        raise CalibrationFileError(f"{path}: expected equally long lists 'names' (strings), 'neutral' and "
                                   "'max' (finite numbers)")
    if len(set(names)) != len(names):
        raise CalibrationFileError(f"{path}: 'names' has duplicates")
    return Calibration(str(data.get("name", name)), tuple(names), tuple(map(float, neutral)),
                       tuple(map(float, maximum)), int(data.get("frames", 0) or 0), str(data.get("stream", "")))
