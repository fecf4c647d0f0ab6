"""Shared fixtures: write graph files, run the CLI in-process or as a subprocess."""

from __future__ import annotations

import os
import subprocess
import textwrap
from pathlib import Path

import pytest

from facegraph.engine.cli.main import main as cli_main
from tests.support import FACEGRAPH


def pytest_configure(config):
    config.addinivalue_line("markers", "requires_model: needs the face model; installed into the model store "
                                       "before the test (deselect with -m 'not requires_model')")


@pytest.fixture(autouse=True)
def _model_for_marked_tests(request):
    """A test marked requires_model gets the face model installed first (once; then it is a cache hit)."""
    if request.node.get_closest_marker("requires_model") is not None:
        from facegraph.engine import models
        from facegraph.plugins.face.mediapipe.bundle import MODEL_NAME

        models.ensure(MODEL_NAME)


@pytest.fixture
def udp():
    """A UDP socket on 127.0.0.1 (a receiver): reads time out after 2 s."""
    import socket

    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(2)
    yield sock
    sock.close()


@pytest.fixture
def write_graph(tmp_path):
    """Write YAML text (dedented) to a file and return its path."""

    def write(text: str, name: str = "graph.yaml") -> Path:
        path = tmp_path / name
        path.write_text(textwrap.dedent(text), encoding="utf-8")
        return path

    return write


@pytest.fixture
def cli(capsys):
    """Run `facegraph ARGS...` in-process; returns (exit code, stdout, stderr)."""

    def run(*args: str):
        code = cli_main([str(a) for a in args])
        out, err = capsys.readouterr()
        return code, out, err

    return run


def run_facegraph(*args: str, env: dict | None = None, timeout: float = 60, **kwargs) -> subprocess.CompletedProcess:
    """Run the installed `facegraph` console script as a real subprocess (tests.support.start_facegraph: in the
    background)."""
    full_env = dict(os.environ, **(env or {}))
    return subprocess.run([str(FACEGRAPH), *map(str, args)], capture_output=True, text=True, timeout=timeout,
                          env=full_env, **kwargs)
