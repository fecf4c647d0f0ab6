"""Every file a node reads, named as a FIFO, /dev/zero or a folder: one line each, never a hang or a traceback.

Driven by the registry, so a new node type's `file="read"` field is probed by default.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.support import REPO

pytestmark = [pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this system")]


def test_every_read_field_refuses_a_fifo_dev_zero_and_a_folder_in_one_line(tmp_path):
    probe = Path(__file__).with_name("probe_file_fields.py")
    try:
        done = subprocess.run([sys.executable, str(probe), str(tmp_path)], capture_output=True, text=True,
                              timeout=300, cwd=REPO)
        lines = done.stdout.splitlines()
    except subprocess.TimeoutExpired as exc:
        lines = (exc.stdout or b"").decode().splitlines() if isinstance(exc.stdout, bytes) else (exc.stdout or "").splitlines()
        last = json.loads(lines[-1]) if lines else {}
        pytest.fail(f"hung on {last.get('type')}.{last.get('field')} = {last.get('kind')}")
    results = [json.loads(line) for line in lines if '"outcome": "started"' not in line]
    assert done.returncode == 0, done.stderr[-2000:]
    assert len(results) >= 40, results            # 13 node types, 20 fields, 3 kinds today
    bad = [r for r in results if r["outcome"] == "traceback" or (r["outcome"] == "refused" and "\n" in r["message"])]
    assert not bad, bad
    opened = [r for r in results if r["outcome"] == "opened"]
    assert not opened, opened                      # none of them is a file any node can use
