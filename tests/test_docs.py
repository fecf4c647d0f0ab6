"""The docs are pages that build (MkDocs, warnings as errors), a node reference that matches the registry, and\ncode blocks that run (or say why they do not: a `<!-- skip: reason -->` line before the block)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from facegraph.engine.cli.reference import node_reference
from facegraph.engine.registry import load_registry
from tests.support import REPO

REFERENCE = REPO / "docs" / "nodes-reference.md"


def test_the_node_reference_is_what_the_registry_says():
    assert REFERENCE.read_text(encoding="utf-8") == node_reference(), (
        "docs/nodes-reference.md is stale: .venv/bin/python -m facegraph.engine.cli.reference > docs/nodes-reference.md")


def test_every_node_type_port_and_field_is_documented():
    registry = load_registry(entry_points=False)
    missing = []
    for type_name, cls in registry.types.items():
        if not cls.description():
            missing.append(f"{type_name}: no docstring")
        for name, port in {**cls.inputs, **cls.outputs}.items():
            if not port.doc:
                missing.append(f"{type_name}: port '{name}'")
        for name, field in cls.config_schema.fields.items():
            if not field.doc:
                missing.append(f"{type_name}: config '{name}'")
    assert not missing, missing


def test_the_site_builds_with_warnings_as_errors(tmp_path):
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(tmp_path / "site")],
                          cwd=REPO, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    assert (tmp_path / "site" / "stage1" / "index.html").exists()
    assert "regressor.geometry" in (tmp_path / "site" / "nodes-reference" / "index.html").read_text()


def test_a_broken_link_fails_the_build(tmp_path):
    """The strict build catches what it should: a page linking to a page that does not exist."""
    import shutil

    shutil.copytree(REPO / "docs", tmp_path / "docs")
    shutil.copy(REPO / "mkdocs.yml", tmp_path / "mkdocs.yml")
    (tmp_path / "docs" / "api.md").write_text("# API\n\nSee [nowhere](no-such-page.md).\n")
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(tmp_path / "site")],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode != 0 and "no-such-page.md" in done.stdout + done.stderr


# --- the code blocks of README and docs run ----------------------------------------------------------------

BLOCK = re.compile(r"(?:<!-- (skip|file): ([^\n]*?) -->\n)?```(python|sh)\n(.*?)```", re.S)


def tracked_pages() -> list[Path]:
    """README and the docs pages git tracks (a page being written is checked once it is committed)."""
    listed = subprocess.run(["git", "ls-files", "README.md", "docs/*.md"], cwd=REPO, capture_output=True, text=True)
    return [REPO / name for name in listed.stdout.split()]


def doc_blocks() -> list[tuple[str, str, str | None, str, str]]:
    """(page:line, language, marker, marker argument, code) of every python/sh block."""
    blocks = []
    for page in tracked_pages():
        text = page.read_text(encoding="utf-8")
        for m in BLOCK.finditer(text):
            line = text.count("\n", 0, m.start(3)) + 1
            blocks.append((f"{page.relative_to(REPO)}:{line}", m.group(3), m.group(1), (m.group(2) or "").strip(),
                           m.group(4)))
    return blocks


BLOCKS = doc_blocks()
RUN = [b for b in BLOCKS if b[2] is None]


def test_blocks_that_do_not_run_say_why_and_file_blocks_are_that_file():
    assert len(BLOCKS) > 30 and len(RUN) >= 5
    for where, _, marker, argument, code in BLOCKS:
        if marker == "skip":
            assert len(argument) > 10, f"{where}: <!-- skip: ... --> needs a reason"
        elif marker == "file":
            assert (REPO / argument).read_text(encoding="utf-8").endswith(code), f"{where}: not the text of {argument}"


@pytest.fixture
def sandbox(tmp_path, monkeypatch):
    """A working folder where the repository's graphs, benchmarks and .venv are what the docs expect."""
    for name in ("graphs", "benchmarks", ".venv"):
        if (REPO / name).exists():
            (tmp_path / name).symlink_to(REPO / name)
    (tmp_path / "out").mkdir()
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("FACEGRAPH_DATA_DIR", str(tmp_path / "data"))   # calibrations, keys: not the user's
    return tmp_path


@pytest.mark.parametrize("where, code", [(b[0], b[4]) for b in RUN if b[1] == "python"], ids=lambda v: v[:40])
def test_python_block_runs(where, code, sandbox, capsys):
    exec(compile(code, where, "exec"), {"__name__": "__doc_block__"})


@pytest.mark.parametrize("where, code", [(b[0], b[4]) for b in RUN if b[1] == "sh"], ids=lambda v: v[:40])
def test_command_block_runs(where, code, sandbox):
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    done = subprocess.run(["bash", "-e", "-c", code], cwd=sandbox, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f"{where}: {done.stderr[-2000:]}"
