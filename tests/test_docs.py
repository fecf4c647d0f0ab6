"""The docs are pages that build (MkDocs, warnings as errors) and a node reference that matches the registry."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from facegraph.engine.reference import node_reference
from facegraph.engine.registry import load_registry

REPO = Path(__file__).resolve().parents[1]
REFERENCE = REPO / "docs" / "nodes-reference.md"


def test_the_node_reference_is_what_the_registry_says():
    assert REFERENCE.read_text(encoding="utf-8") == node_reference(), (
        "docs/nodes-reference.md is stale: .venv/bin/python -m facegraph.engine.reference > docs/nodes-reference.md")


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
