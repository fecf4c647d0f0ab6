"""facegraph's per-user folders, by platform convention: a cache (models, recreatable) and data (calibrations)."""

from __future__ import annotations

import os
import sys
from pathlib import Path


def platform_dir(kind: str) -> Path:
    """The `facegraph` folder under the platform's per-user `cache` or `data` location (not created)."""
    home = Path.home()
    if sys.platform == "win32":
        variable, fallback = ("LOCALAPPDATA", home / "AppData" / "Local") if kind == "cache" else \
            ("APPDATA", home / "AppData" / "Roaming")
        base = Path(os.environ.get(variable) or fallback)
    elif sys.platform == "darwin":
        base = home / "Library" / ("Caches" if kind == "cache" else "Application Support")
    elif kind == "cache":
        base = Path(os.environ.get("XDG_CACHE_HOME") or home / ".cache")
    else:
        base = Path(os.environ.get("XDG_DATA_HOME") or home / ".local" / "share")
    return base / "facegraph"


def data_dir() -> Path:
    """facegraph's per-user data folder: $FACEGRAPH_DATA_DIR when set, else platform_dir("data")."""
    override = os.environ.get("FACEGRAPH_DATA_DIR")
    return Path(override) if override else platform_dir("data")
