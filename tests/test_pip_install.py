"""A pip user's install: the wheel built from this checkout, installed into a fresh venv outside it, runs the
README's common tasks after `facegraph init` (the sample graphs, media and rigs travel as package data).

The venv gets the wheel alone (`--no-deps`); its dependencies come from this test run's own environment
through a .pth line, so the test needs no download of numpy, OpenCV or LiteRT again. What it checks is
the wheel: that facegraph imports from the venv, not from the checkout, and that its data is complete.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from tests.support import REPO

pytestmark = pytest.mark.requires_model


@pytest.fixture(scope="module")
def venv(tmp_path_factory) -> Path:
    """A fresh venv with only the built wheel installed; returns its bin folder."""
    root = tmp_path_factory.mktemp("pip-user")
    source = root / "source"   # the tracked files only, as a clean clone has them (no stale build/ folder)
    listed = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True, text=True, check=True).stdout
    for name in filter(None, listed.split("\0")):
        if (REPO / name).is_file():
            (source / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / name, source / name)
    wheels = root / "wheels"
    built = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", str(wheels), str(source)],
                           capture_output=True, text=True)
    assert built.returncode == 0, built.stderr[-2000:]
    wheel = next(wheels.glob("facegraph-*.whl"))
    subprocess.run([sys.executable, "-m", "venv", str(root / "venv")], check=True)
    bin_dir = root / "venv" / ("Scripts" if os.name == "nt" else "bin")
    installed = subprocess.run([str(bin_dir / "python"), "-m", "pip", "install", "--quiet", "--no-deps", "--no-index",
                                str(wheel)], capture_output=True, text=True)
    assert installed.returncode == 0, installed.stderr[-2000:]
    site = subprocess.run([str(bin_dir / "python"), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          capture_output=True, text=True, check=True).stdout.strip()
    (Path(site) / "test-deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")   # after the venv's own
    return bin_dir


def facegraph(bin_dir: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return subprocess.run([str(bin_dir / "facegraph"), *args], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=300)


def test_the_wheel_imports_from_the_venv_not_the_checkout(venv, tmp_path):
    done = subprocess.run([str(venv / "python"), "-c", "import facegraph.engine, facegraph.graphs as g; "
                           "print(facegraph.engine.__file__); print(g.__file__)"],
                          cwd=tmp_path, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    for line in done.stdout.split():
        assert str(REPO) not in line and str(venv.parent) in line, line


def test_a_pip_user_runs_the_common_tasks_after_init(venv, tmp_path):
    done = facegraph(venv, "run", "image_to_expression", cwd=tmp_path)   # no checkout here: the hint names init
    assert done.returncode == 1 and "`facegraph init DIR` copies the samples" in done.stderr, done.stderr

    done = facegraph(venv, "init", "show", cwd=tmp_path)
    assert done.returncode == 0 and "next: cd show && facegraph run graphs/image_to_expression.yaml" in done.stdout
    project = tmp_path / "show"
    tracked = subprocess.run(["git", "ls-files", "graphs"], cwd=REPO, capture_output=True, text=True).stdout.split()
    missing = [p for p in tracked if not p.endswith("__init__.py") and not (project / p).is_file()]
    assert not missing, f"not shipped in the wheel: {missing}"

    graphs = sorted(str(p.relative_to(project)) for p in (project / "graphs").glob("*.yaml"))
    done = facegraph(venv, "validate", *graphs, cwd=project)
    assert done.returncode == 0, done.stderr
    assert done.stdout.count(": ok") == len(graphs) >= 15

    done = facegraph(venv, "run", "graphs/image_to_expression.yaml", "--quiet", cwd=project)   # the README's demo
    assert done.returncode == 0, done.stderr
    rows = [json.loads(line) for line in (project / "out" / "expression.jsonl").read_text().splitlines()]
    assert len(rows) == 1 and rows[0]["value"]["faces"][0]["values"]["jawOpen"] >= 0, rows

    done = facegraph(venv, "run", "graphs/sine_to_csv.yaml", "--quiet", cwd=project)
    assert done.returncode == 0, done.stderr
    done = facegraph(venv, "rig", "render", "graphs/rigs/facs50/rig.yaml", "-o", "neutral.png", cwd=project)
    assert done.returncode == 0 and (project / "neutral.png").stat().st_size > 1000, done.stderr

    done = facegraph(venv, "init", "show", cwd=tmp_path)   # again: nothing is overwritten
    assert done.returncode == 0 and "0 files copied" in done.stdout and "already there (kept)" in done.stdout


def test_every_tracked_sample_file_is_package_data():
    """The fast check (no wheel): each tracked file under graphs/ matches a package-data glob of pyproject.toml."""
    import tomllib

    globs = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["facegraph.graphs"]
    covered = {p for pattern in globs for p in (REPO / "graphs").glob(pattern) if p.is_file()}
    tracked = subprocess.run(["git", "ls-files", "graphs"], cwd=REPO, capture_output=True, text=True).stdout.split()
    missing = [name for name in tracked if not name.endswith("__init__.py") and REPO / name not in covered]
    assert not missing, f"add a package-data glob for: {missing}"
