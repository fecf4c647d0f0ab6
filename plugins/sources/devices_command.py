"""`facegraph devices` (this plugin's `facegraph_cli_commands` hook): the cameras source.camera can open here.

Linux lists /dev/video* with the names sysfs gives; Windows and macOS have no listing in
OpenCV, so indices 0..N-1 are opened in turn (`--probe N`, also forced on Linux by it).
"""

from __future__ import annotations

import argparse
import sys

from facegraph.engine.cli.commands import Command


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the `devices` subcommand on the main parser's subparsers."""
    parser = sub.add_parser("devices", help="list the cameras (device values for source.camera)")
    parser.add_argument("--probe", type=int, metavar="N", default=None,
                        help="open camera indices 0..N-1 and list those that deliver a frame "
                             "(the default off Linux, with N=5)")


def run(args: argparse.Namespace) -> int:
    """Print one camera a line on stdout; none found is one line on stderr and exit 1."""
    from facegraph.plugins.sources.camera_backends import list_devices, os_family, probe

    count = args.probe
    if count is not None and count < 1:
        print(f"facegraph: --probe: expected a count >= 1, found {count}", file=sys.stderr)
        return 1
    if count is None and os_family(sys.platform) == "linux":
        found, how = list_devices(), "no /dev/video* on this machine"
    else:
        count = count or 5
        found, how = probe(count), f"no camera opened at indices 0..{count - 1}"
    if not found:
        print(f"facegraph: no cameras found ({how})", file=sys.stderr)
        return 1
    for line in found:
        print(line)
    return 0


COMMAND = Command(add_parser, run)
