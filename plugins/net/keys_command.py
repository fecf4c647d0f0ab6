"""`facegraph keys`: CURVE key pairs for ZeroMQ graphs split across machines (see docs/security.md)."""

from __future__ import annotations

import argparse

from facegraph.plugins.net import keys
from facegraph.engine.cli.commands import Command


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the `keys` subcommand on the main parser's subparsers."""
    parser = sub.add_parser("keys", help="CURVE keys for ZeroMQ between machines (new, add, list)")
    actions = parser.add_subparsers(dest="keys_command", required=True, metavar="ACTION")
    new = actions.add_parser("new", help="make a key pair NAME (secret kept 0600 in the user folder)")
    new.add_argument("name", metavar="NAME")
    add = actions.add_parser("add", help="store a peer's public key (from its `facegraph keys list`) as NAME")
    add.add_argument("name", metavar="NAME")
    # REMAINDER: a Z85 key may begin with '-', which argparse would otherwise take for an option
    # (1 key in 85 that `keys new` makes)
    add.add_argument("public", metavar="PUBLIC_KEY", nargs=argparse.REMAINDER)
    actions.add_parser("list", help="every stored key: name, public key, whether its secret is here")


def run(args: argparse.Namespace) -> int:
    """Key store errors are KeyStoreError (one line, exit 1, printed by the main command)."""
    if args.keys_command == "new":
        public = keys.new_pair(args.name)
        print(f"{args.name}: {public.decode()}")
        print(f"(public key; give it to the peer: facegraph keys add {args.name} '{public.decode()}'; "
              f"the secret stays in {keys.keys_dir()})")
    elif args.keys_command == "add":
        if len(args.public) != 1:
            raise keys.KeyStoreError(f"keys add {args.name}: expected one PUBLIC_KEY (40 characters of Z85, "
                                     f"from the peer's `facegraph keys list`), found {len(args.public)} arguments")
        keys.add_public(args.name, args.public[0])
        print(f"{args.name}: added to {keys.keys_dir()}")
    else:
        rows = keys.listing()
        if not rows:
            print(f"no keys in {keys.keys_dir()} (make one with `facegraph keys new NAME`)")
        width = max((len(name) for name, _, _ in rows), default=0)
        for name, public, has_secret in rows:
            print(f"{name:<{width}}  {public}  {'pair (secret here)' if has_secret else 'public only (a peer)'}")
    return 0


COMMAND = Command(add_parser, run)
