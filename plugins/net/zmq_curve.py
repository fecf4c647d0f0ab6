"""CURVE authentication and encryption for sink.zmq / source.zmq (keys from plugins/net/keys.py).

The end that binds is the CURVE server: it names its own key pair (`curve_key`) and the public
keys of the peers it lets in (`curve_clients`); a ZAP handler (pyzmq's ThreadAuthenticator)
refuses every other key, and a plaintext peer fails the handshake: nothing it sends arrives.
The end that connects is the client: its own pair and the server's public key (`curve_server`);
a server with another key fails the handshake. All traffic is encrypted.
"""

from __future__ import annotations

import itertools
import logging
import threading

from facegraph.engine import ConfigError, Field
from facegraph.plugins.net.keys import KeyStoreError, public_key, secret_pair

log = logging.getLogger("facegraph")

FIELDS = {
    "curve_key": Field(str, "", "CURVE: this end's key pair (`facegraph keys new NAME`); empty = plaintext"),
    "curve_server": Field(str, "", "CURVE, connecting end: the binding peer's public key name"),
    "curve_clients": Field(list, [], "CURVE, binding end: the public key names of the peers let in", items=str),
}


def check_config(config) -> None:
    """ConfigError naming the field for a CURVE setting that cannot work (the key files are read here)."""
    if not config.curve_key:
        for field in ("curve_server", "curve_clients"):
            if getattr(config, field):
                raise ConfigError(field, "needs curve_key (this end's key pair) as well")
        return
    if config.bind:
        if config.curve_server:
            raise ConfigError("curve_server", "only for the connecting end; the binding end lists curve_clients")
        if not config.curve_clients:
            raise ConfigError("curve_clients", "the binding end needs the public key names of the peers it lets in")
    elif config.curve_clients:
        raise ConfigError("curve_clients", "only for the binding end; the connecting end names curve_server")
    elif not config.curve_server:
        raise ConfigError("curve_server", "the connecting end needs the binding peer's public key name")
    _keys(config)


def _keys(config):
    """(public, secret, peer public keys) from the key store; ConfigError naming the field."""
    try:
        public, secret = secret_pair(config.curve_key)
    except KeyStoreError as exc:
        raise ConfigError("curve_key", str(exc)) from None
    peers = []
    field = "curve_clients" if config.bind else "curve_server"
    for i, name in enumerate(config.curve_clients if config.bind else [config.curve_server]):
        try:
            peers.append(public_key(name))
        except KeyStoreError as exc:
            raise ConfigError(field + (f"[{i}]" if config.bind else ""), str(exc)) from None
    return public, secret, peers


class _Authenticator:
    """One ZAP handler per ZeroMQ context, shared by every CURVE server socket; each has a ZAP domain."""

    _lock = threading.Lock()
    _auth = None
    _domains: dict[str, tuple[str, frozenset[bytes]]] = {}
    _refused: set[tuple[str, bytes]] = set()
    _ids = itertools.count()

    @classmethod
    def register(cls, context, node_id: str, allowed: list[bytes]) -> str:
        from zmq.auth.thread import ThreadAuthenticator

        with cls._lock:
            if cls._auth is None:
                auth = ThreadAuthenticator(context, log=logging.getLogger("facegraph.zap"))
                auth.start()
                cls._auth = auth
            domain = f"facegraph-{next(cls._ids)}"
            cls._domains[domain] = (node_id, frozenset(allowed))
            cls._auth.configure_curve_callback(domain, credentials_provider=cls)
            return domain

    @classmethod
    def unregister(cls, domain: str) -> None:
        with cls._lock:
            cls._domains.pop(domain, None)
            if cls._auth is not None:
                cls._auth.credentials_providers.pop(domain, None)
            if not cls._domains and cls._auth is not None:
                cls._auth.stop()
                cls._auth = None

    @classmethod
    def callback(cls, domain: str, key: bytes) -> bool:
        """ZAP: let in a listed key of this domain; log each refused key once."""
        node_id, allowed = cls._domains.get(domain, ("?", frozenset()))
        if key in allowed:
            return True
        if (domain, key) not in cls._refused:
            cls._refused.add((domain, key))
            log.warning("node '%s': refused a peer with CURVE public key %s (not in curve_clients)",
                        node_id, key.decode("ascii", "replace"))
        return False


def secure(socket, config, node_id: str) -> str | None:
    """Set CURVE options on `socket` before it binds or connects; returns the ZAP domain to release, if any.

    A server's ZAP handler is started first: without one libzmq would let any client key in.
    """
    import zmq

    if not config.curve_key:
        return None
    public, secret, peers = _keys(config)
    socket.curve_publickey = public
    socket.curve_secretkey = secret
    if not config.bind:
        socket.curve_serverkey = peers[0]
        return None
    domain = _Authenticator.register(socket.context, node_id, peers)
    socket.setsockopt(zmq.ZAP_ENFORCE_DOMAIN, 1)   # no handler answering: refuse, never let in
    socket.zap_domain = domain.encode()
    socket.curve_server = True
    return domain


def release(domain: str | None) -> None:
    if domain is not None:
        _Authenticator.unregister(domain)
