"""Ray, the optional distributed engine (`pip install 'facegraph[ray]'`): import it, join or start a cluster.

    ray = connect(address)     # None: a local cluster on this machine; "auto": the running one; HOST:PORT
    ray.shutdown()             # when done (a local cluster stops with it)

Used by `facegraph batch --engine ray` (engine/batch/ray.py) and `rig train --engine ray`
(plugins/training/ray_pool.py). Every failure here is one FacegraphError line before any work:
Ray not installed (names the extra), an address where nothing answers, a cluster that refuses us.
"""

from __future__ import annotations

import logging
import os
import socket
from urllib.parse import urlparse

from facegraph.engine.errors import FacegraphError

EXTRA_HINT = "install the extra: pip install 'facegraph[ray]'"
LOCAL_OBJECT_STORE = 200 * 1024 * 1024   # a local cluster's object store: inputs travel through it, one at a time per task


def import_ray():
    """The ray module; FacegraphError naming the extra when it is not installed."""
    try:
        import ray
    except ImportError:
        raise FacegraphError(f"--engine ray needs Ray, which is not installed; {EXTRA_HINT}") from None
    return ray


def _host_port(address: str) -> tuple[str, int] | None:
    """(host, port) of HOST:PORT or ray://HOST:PORT; None when the text has no port."""
    parsed = urlparse(address if "://" in address else f"tcp://{address}")
    try:
        port = parsed.port
    except ValueError:
        return None
    return (parsed.hostname, port) if parsed.hostname and port else None


def check_address(address: str, timeout: float = 3.0) -> None:
    """FacegraphError unless something accepts a TCP connection at `address` (Ray would retry for a minute)."""
    where = _host_port(address)
    if where is None:
        raise FacegraphError(f"--address {address}: expected auto, HOST:PORT (the head's GCS port, 6379 by default) "
                             "or ray://HOST:PORT")
    try:
        with socket.create_connection(where, timeout=timeout):
            pass
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise FacegraphError(f"--address {address}: no Ray cluster answers there ({reason})") from None


def resolve_auto() -> str:
    """The address `--address auto` means: the cluster `ray start` last ran on this machine (or $RAY_ADDRESS).

    Checked here because Ray would retry a stale one (its head stopped, the record left) for ever.
    """
    try:
        from ray._private.services import canonicalize_bootstrap_address
        found = canonicalize_bootstrap_address("auto")
    except ConnectionError:
        found = None
    except Exception:   # Ray's internals moved: let ray.init look for itself
        return "auto"
    if not found:
        raise FacegraphError("--address auto: no Ray cluster runs on this machine; start one with "
                             "`ray start --head`, or leave out --address for a cluster of this run only")
    try:
        check_address(found)
    except FacegraphError as exc:
        reason = str(exc).split(": ", 2)[-1]
        raise FacegraphError(f"--address auto: {found} ($RAY_ADDRESS, or the cluster `ray start` last ran here) "
                             f"is gone: {reason}") from None
    return found


def precheck(address: str | None) -> None:
    """Everything that can be checked before any work: Ray installed, and a cluster at `address`."""
    import_ray()
    if address == "auto":
        resolve_auto()
    elif address:
        check_address(address)


def connect(address: str | None, num_cpus: int | None = None):
    """Join the cluster at `address` ("auto" = the one `ray start` runs here) or, with None, start a local one.

    A local cluster gets `num_cpus` CPUs, a 200 MB object store and no dashboard. Ray's own
    INFO logs stay quiet; worker output is not echoed (failures come back as results).
    """
    ray = import_ray()
    if address == "auto":
        address = resolve_auto()
    elif address:
        check_address(address)
    options = dict(logging_level=logging.ERROR, log_to_driver=False, ignore_reinit_error=True)
    if not address:
        options.update(num_cpus=num_cpus, include_dashboard=False, object_store_memory=LOCAL_OBJECT_STORE)
    # our own worker processes must not start one each: they are Ray's, with the driver's environment
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    try:
        ray.init(address=address or "local", **options)   # "local": a new cluster, never a stale one
    except (ConnectionError, RuntimeError, ValueError, TimeoutError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        where = f"--address {address}" if address else "starting a local Ray cluster"
        raise FacegraphError(f"{where}: {first}") from None
    return ray
