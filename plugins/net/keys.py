"""CURVE key pairs for ZeroMQ between machines, kept in the user folder (`facegraph keys`).

    <data dir>/keys/NAME.key          public key, ZeroMQ certificate text (mode 0644)
    <data dir>/keys/NAME.key_secret   public and secret key (mode 0600, refused when others can read it)

The files are ZeroMQ's certificate format (zmq.auth.load_certificate reads them). A peer's
public key is added with `facegraph keys add NAME KEY`: only NAME.key, no secret. Keys are
Z85 text of 40 characters (32 bytes).
"""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path

from facegraph.engine.errors import FacegraphError, did_you_mean
from facegraph.engine.files import read_text_limited
from facegraph.engine.user_dirs import data_dir

_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")
_KEY_LINE = re.compile(r'^\s*(public|secret)-key\s*=\s*"([^"]*)"\s*$', re.M)
_Z85 = re.compile(r"[0-9a-zA-Z.\-:+=^!/*?&<>()\[\]{}@%$#]{40}")
_CERT = """#   ****  facegraph CURVE key '{name}' ({what})  ****
#   ZeroMQ certificate format; made by `facegraph keys`
metadata
curve
    public-key = "{public}"
"""


class KeyStoreError(FacegraphError):
    """A key name, file or value is wrong; one line naming it."""


def keys_dir() -> Path:
    return data_dir() / "keys"


def check_name(name: str) -> None:
    if not _NAME.fullmatch(name):
        raise KeyStoreError(f"key name {name!r}: expected letters, digits, '-', '_' or '.' (at most 64, no folders)")


def check_z85(text: str, what: str = "key") -> bytes:
    """The key as bytes of Z85 text, or KeyStoreError: 40 characters of the Z85 alphabet."""
    if not _Z85.fullmatch(text):
        raise KeyStoreError(f"{what}: expected 40 characters of Z85 text (as `facegraph keys list` prints), "
                            f"found {text[:60]!r}")
    return text.encode("ascii")


def _write(path: Path, text: str, mode: int) -> None:
    """Create `path` with `mode` from the start (never a moment readable by others); refuses to replace."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, mode)
    except FileExistsError:
        raise KeyStoreError(f"{path} exists; refusing to replace a key (remove it first)") from None
    with os.fdopen(fd, "w", encoding="ascii") as f:
        f.write(text)


def new_pair(name: str) -> bytes:
    """Make a key pair NAME; returns its public key (Z85)."""
    import zmq

    check_name(name)
    folder = _make_folder()
    for suffix in (".key", ".key_secret"):
        if (folder / f"{name}{suffix}").exists():
            raise KeyStoreError(f"key '{name}' exists in {folder}; refusing to replace it")
    public, secret = zmq.curve_keypair()
    _write(folder / f"{name}.key_secret", _CERT.format(name=name, what="secret", public=public.decode())
           + f'    secret-key = "{secret.decode()}"\n', 0o600)
    _write(folder / f"{name}.key", _CERT.format(name=name, what="public", public=public.decode()), 0o644)
    return public


def add_public(name: str, public: str) -> None:
    """Store a peer's public key under NAME (no secret)."""
    check_name(name)
    key = check_z85(public.strip(), f"public key for '{name}'")
    folder = _make_folder()
    _write(folder / f"{name}.key", _CERT.format(name=name, what="public", public=key.decode()), 0o644)


def _check_folder(folder: Path) -> None:
    """A keys folder others may write to is refused, as a secret file others may read is: whoever can
    write there can swap a peer's public key (and so read the stream) or plant a secret."""
    try:
        mode = stat.S_IMODE(folder.stat().st_mode)
    except OSError:
        return
    if os.name == "posix" and mode & 0o022:
        raise KeyStoreError(f"{folder} is writable by others (mode {mode:o}); anyone could replace its keys: "
                            "run chmod 700 on it")


def _make_folder() -> Path:
    folder = keys_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True, mode=0o700)
    except OSError as exc:   # e.g. the data folder's path is a file
        raise KeyStoreError(f"cannot make the keys folder {folder}: {exc.strerror or exc}") from None
    _check_folder(folder)
    return folder


def _read_keys(path: Path) -> dict[str, str]:
    _check_folder(path.parent)
    try:
        text = read_text_limited(path, 4096, "key file")
    except OSError as exc:
        raise KeyStoreError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise KeyStoreError(f"{path}: not a key file (not text)") from None
    return {kind: value for kind, value in _KEY_LINE.findall(text)}


def names() -> list[str]:
    folder = keys_dir()
    return sorted(p.name[:-4] for p in folder.glob("*.key")) if folder.is_dir() else []


def _missing(name: str, what: str) -> KeyStoreError:
    return KeyStoreError(f"no {what} '{name}' in {keys_dir()}{did_you_mean(name, names())} "
                         f"(make one with `facegraph keys new {name}`, or add a peer's with `facegraph keys add`)")


def public_key(name: str) -> bytes:
    """NAME's public key (Z85 bytes)."""
    check_name(name)
    path = keys_dir() / f"{name}.key"
    if not path.exists():
        raise _missing(name, "key")
    public = _read_keys(path).get("public")
    if public is None:
        raise KeyStoreError(f"{path}: no public-key line")
    return check_z85(public, f"{path}: public-key")


def secret_pair(name: str) -> tuple[bytes, bytes]:
    """NAME's (public, secret) keys (Z85 bytes); refused when the secret file is readable by others."""
    check_name(name)
    path = keys_dir() / f"{name}.key_secret"
    if not path.exists():
        if (keys_dir() / f"{name}.key").exists():
            raise KeyStoreError(f"key '{name}' in {keys_dir()} has no secret: it is a peer's public key "
                                f"(name a key pair made here by `facegraph keys new`)")
        raise _missing(name, "key")
    mode = stat.S_IMODE(path.stat().st_mode)
    if os.name == "posix" and mode & 0o077:
        raise KeyStoreError(f"{path} is readable by others (mode {mode:o}); run chmod 600 on it")
    keys = _read_keys(path)
    if "public" not in keys or "secret" not in keys:
        raise KeyStoreError(f"{path}: expected public-key and secret-key lines")
    import zmq

    public, secret = check_z85(keys["public"], f"{path}: public-key"), check_z85(keys["secret"], f"{path}: secret-key")
    if zmq.curve_public(secret) != public:
        raise KeyStoreError(f"{path}: the public key is not the secret key's (an edited or mixed-up file)")
    return public, secret


def listing() -> list[tuple[str, str, bool]]:
    """(name, public key, has a secret) for every stored key."""
    rows = []
    for name in names():
        try:
            public = public_key(name).decode()
        except KeyStoreError as exc:
            public = f"unreadable: {exc}"
        rows.append((name, public, (keys_dir() / f"{name}.key_secret").exists()))
    return rows
