"""Which Blender runs facegraph's Blender scripts, and running one: a job (JSON) in, one JSON result line out.

FACEGRAPH_BLENDER names either a `blender` executable (run as `blender --background --factory-startup
--python-exit-code 1 --python SCRIPT -- JOB`) or a Python that imports bpy (the bpy module from the
package index, e.g. `make blender`'s .venv-blender/bin/python; run as `PYTHON SCRIPT JOB`). Unset:
`blender` on PATH. The script prints its result as the last line of stdout (`{"ok": ...}` or
`{"error": "one line"}`); anything else Blender prints goes to the debug log.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from facegraph.engine.errors import NodeError

log = logging.getLogger("facegraph")

ENV = "FACEGRAPH_BLENDER"
HOW = ("set FACEGRAPH_BLENDER to a blender executable, or to a Python with the bpy module "
       "(`make blender` makes .venv-blender/bin/python)")


class BlenderError(NodeError):
    """No Blender to run, or the script in it failed; the message is one line."""


def find_blender() -> Path:
    """The Blender executable or bpy Python to use; BlenderError saying how to get one."""
    named = os.environ.get(ENV, "").strip()
    if named:
        path = Path(named).expanduser()
        if not path.is_file():
            raise BlenderError(f"{ENV}={named}: no such file; {HOW}")
        return path
    found = shutil.which("blender")
    if found is None:
        raise BlenderError(f"no Blender found: {HOW}")
    return Path(found)


def is_python(path: Path) -> bool:
    """A Python interpreter (bpy as a module) rather than Blender's own executable."""
    return path.name.lower().startswith("python")


def command(blender: Path, script: Path, *args: str) -> list[str]:
    """The command line that runs `script` with `args` in `blender` (the script reads them after "--" when
    Blender's own executable runs it, else from sys.argv[1:])."""
    if is_python(blender):
        return [str(blender), str(script), *args]
    return [str(blender), "--background", "--factory-startup", "--python-exit-code", "1",
            "--python", str(script), "--", *args]


def run_script(script: Path, job: dict, timeout: float = 600.0) -> dict:
    """Run `script` inside Blender with `job`; its result dict, or BlenderError with the script's one line."""
    blender = find_blender()
    with tempfile.TemporaryDirectory(prefix="facegraph-blender-") as tmp:
        job_file = Path(tmp) / "job.json"
        job_file.write_text(json.dumps(job), encoding="utf-8")
        try:
            done = subprocess.run(command(blender, script, str(job_file)), capture_output=True, text=True,
                                  timeout=timeout)
        except subprocess.TimeoutExpired:
            raise BlenderError(f"Blender ({blender}) did not finish within {timeout:g} s") from None
        except OSError as exc:
            raise BlenderError(f"cannot run Blender ({blender}): {exc.strerror or exc}") from None
    lines = [line for line in done.stdout.splitlines() if line.startswith("{")]
    log.debug("blender %s: %s", blender, (done.stdout + done.stderr)[-2000:])
    try:
        result = json.loads(lines[-1]) if lines else {}
    except json.JSONDecodeError:
        result = {}
    if "error" in result:
        raise BlenderError(result["error"])
    if done.returncode != 0 or "ok" not in result:
        tail = (done.stderr or done.stdout).strip().splitlines()
        raise BlenderError(f"Blender ({blender}) failed (exit {done.returncode}): {tail[-1] if tail else 'no output'}")
    return result
