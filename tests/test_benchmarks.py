"""Every benchmark still starts: `--help` imports all it needs (a module moved or renamed breaks it here, not
on the day someone measures). The MediaPipe workers (mp_*.py) run in the reference venv and the helper
modules (frames.py, _reference.py) have no command line: both are left out."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.support import REPO

SCRIPTS = sorted(p for p in (REPO / "benchmarks").glob("*.py") if not p.name.startswith(("mp_", "_"))
                 and 'if __name__ == "__main__"' in p.read_text(encoding="utf-8"))   # not the helper modules


def test_there_are_benchmarks_to_check():
    assert len(SCRIPTS) >= 15


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_the_benchmark_starts(script):
    done = subprocess.run([sys.executable, str(script), "--help"], cwd=REPO, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0 and "usage:" in done.stdout, done.stderr[-2000:]
