"""The Blender to test with: FACEGRAPH_BLENDER, else `make blender`'s .venv-blender, else `blender` on PATH.

Without one these tests skip, unless FACEGRAPH_REQUIRE_BLENDER is set (.ci/run sets it): then they
fail, so CI never passes by skipping them.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.support import REPO

LOCAL = REPO / ".venv-blender" / ("Scripts/python.exe" if sys.platform == "win32" else "bin/python")


@pytest.fixture(scope="session")
def blender() -> Path:
    named = os.environ.get("FACEGRAPH_BLENDER") or (str(LOCAL) if LOCAL.is_file() else shutil.which("blender"))
    if not named:
        if os.environ.get("FACEGRAPH_REQUIRE_BLENDER"):
            pytest.fail("FACEGRAPH_REQUIRE_BLENDER is set but no Blender was found: make blender")
        pytest.skip("no Blender (make blender, or FACEGRAPH_BLENDER=/path/to/blender)")
    os.environ["FACEGRAPH_BLENDER"] = named   # for the graphs these tests run, and their subprocesses
    return Path(named)


@pytest.fixture(scope="session")
def bpy_run(blender):
    """Run a few lines of bpy in that Blender; returns its stdout (a failing script fails the test)."""
    def run(code: str, *args: str) -> str:
        from facegraph.plugins.blender.runtime import is_python

        script = f"import sys\nargs = sys.argv[sys.argv.index('--') + 1:] if '--' in sys.argv else sys.argv[1:]\n{code}"
        if is_python(blender):
            command = [str(blender), "-c", script, *args]
        else:
            command = [str(blender), "--background", "--factory-startup", "--python-exit-code", "1",
                       "--python-expr", script, "--", *args]
        done = subprocess.run(command, capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
        return done.stdout

    return run
