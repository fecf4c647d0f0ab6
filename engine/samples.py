"""The sample graphs, media and rigs shipped in the package (`facegraph.graphs`, the repository's graphs/).

A pip-installed user has no checkout: `facegraph init DIR` copies them into DIR/graphs, where
every graph's relative paths (graphs/media/..., graphs/rigs/...) resolve as in a checkout.
"""

from __future__ import annotations

import shutil
from importlib import resources
from pathlib import Path

PACKAGE = "facegraph.graphs"
SKIPPED = ("__init__.py", "__pycache__")


def root():
    """The shipped graphs folder (a Traversable; a real folder in a wheel or an editable install)."""
    return resources.files(PACKAGE)


def shipped_graphs() -> list[str]:
    """Names of the shipped graphs, e.g. 'webcam_rig_vmc' (graphs/webcam_rig_vmc.yaml)."""
    return sorted(entry.name.removesuffix(".yaml") for entry in root().iterdir() if entry.name.endswith(".yaml"))


def sample_files() -> list[str]:
    """Every shipped file, as a path relative to the graphs folder ('rigs/facs50/rig.yaml')."""
    found = []

    def walk(folder, prefix: str) -> None:
        for entry in sorted(folder.iterdir(), key=lambda e: e.name):
            if entry.name in SKIPPED or entry.name.endswith(".pyc"):
                continue
            if entry.is_dir():
                walk(entry, f"{prefix}{entry.name}/")
            else:
                found.append(prefix + entry.name)

    walk(root(), "")
    return found


def copy_samples(dest: Path) -> tuple[list[Path], list[Path]]:
    """Copy every shipped file into dest/graphs; (copied, kept): a file already there is kept, never overwritten."""
    copied, kept = [], []
    base = root()
    for relative in sample_files():
        target = dest / "graphs" / relative
        if target.exists():
            kept.append(target)
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        with resources.as_file(base.joinpath(*relative.split("/"))) as source:
            shutil.copyfile(source, target)
        copied.append(target)
    return copied, kept
