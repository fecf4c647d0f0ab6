"""`facegraph blender addon --out DIR`: write the live add-on (live_addon.py) as DIR/facegraph_live.py for Blender."""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from facegraph.engine.cli.commands import Command
from facegraph.engine.errors import FacegraphError

ADDON = Path(__file__).with_name("live_addon.py")
NAME = "facegraph_live.py"


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the `blender` subcommand and its `addon` action on the main parser's subparsers."""
    parser = sub.add_parser("blender", help="Blender: write the live add-on (docs/blender.md)")
    actions = parser.add_subparsers(dest="blender_command", required=True, metavar="ACTION")
    addon = actions.add_parser("addon", help=f"write the live add-on as DIR/{NAME} (install it in Blender)")
    addon.add_argument("--out", required=True, metavar="DIR", help="folder to write it into (made if missing)")


def run(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise FacegraphError(f"--out {out}: not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(ADDON, out / NAME)
    except OSError as exc:
        raise FacegraphError(f"--out {out}: cannot write {NAME}: {exc.strerror or exc}") from None
    print(f"wrote {out / NAME}: in Blender, Edit > Preferences > Add-ons > Install from Disk, then "
          "3D View > Sidebar > facegraph")
    return 0


COMMAND = Command(add_parser, run)
