"""Live mapper hot-swap: a small OSC server on a local port that loads another mapper file.

    /facegraph/mapper/<node_id>/load  "path/to/other.onnx"

sent to 127.0.0.1:<control_port> (the node's config). The file is loaded and checked in the
server's thread while the old mapper keeps running; only a good file replaces it, in one
attribute assignment, so at most the frame in flight uses the old mapping. A file that fails
leaves the old mapper running. Either way the sender gets a reply on the same socket:
`/facegraph/mapper/<node_id>/loaded "path"` or `/facegraph/mapper/<node_id>/error "why"`,
and the result is logged (a failure is also counted as a node error).

    /facegraph/mapper/<node_id>/calibrate  "NAME"

(mapper.mlp) applies performer NAME's saved calibration to the running file the same way
(the reply's text says what is now mapping).
"""

from __future__ import annotations

import logging
from collections.abc import Callable

from pythonosc.dispatcher import Dispatcher
from pythonosc.osc_message_builder import OscMessageBuilder

from facegraph.engine.errors import FacegraphError, NodeError
from facegraph.plugins.net.osc_listener import OscListener

log = logging.getLogger("facegraph")


def address(node_id: str, verb: str) -> str:
    return f"/facegraph/mapper/{node_id}/{verb}"


class ControlServer:
    """Serves `load` messages for one node; `loader(path)` raises FacegraphError/ValueError when it refuses."""

    def __init__(self, node_id: str, host: str, port: int, loader: Callable[[str], str],
                 on_error: Callable[[Exception], None] = lambda exc: None,
                 calibrator: Callable[[str], str] | None = None):
        self.node_id = node_id
        self.loader = loader
        self.calibrator = calibrator
        self.on_error = on_error
        dispatcher = Dispatcher()
        dispatcher.map(address(node_id, "load"), self._load, needs_reply_address=True)
        if calibrator is not None:
            dispatcher.map(address(node_id, "calibrate"), self._calibrate, needs_reply_address=True)
        dispatcher.set_default_handler(self._unknown, needs_reply_address=True)
        try:
            self.listener = OscListener(host, port, dispatcher, name=f"{node_id}-control")
        except OSError as exc:
            raise NodeError(f"config 'control_port': cannot listen on {host}:{port}: {exc.strerror or exc}") from None
        self.port = self.listener.port

    def _reply(self, client, verb: str, text: str) -> None:
        builder = OscMessageBuilder(address(self.node_id, verb))
        builder.add_arg(text)
        self.listener.send(builder.build().dgram, client)

    def _load(self, client, _address, *args) -> None:
        self._run(client, self.loader, "load", "a file path", args)

    def _calibrate(self, client, _address, *args) -> None:
        self._run(client, self.calibrator, "calibrate", "a calibration name", args)

    def _run(self, client, action: Callable[[str], str], verb: str, what: str, args: tuple) -> None:
        if len(args) != 1 or not isinstance(args[0], str):
            self._fail(client, ValueError(f"{verb} expects one string argument ({what}), found {args!r}"))
            return
        try:
            message = action(args[0])
        except (FacegraphError, ValueError, OSError) as exc:
            self._fail(client, exc)
            return
        log.info("node '%s': %s", self.node_id, message)
        self._reply(client, "loaded", args[0] if verb == "load" else message)

    def _unknown(self, client, osc_address, *args) -> None:
        self._reply(client, "error", f"unknown address {osc_address}; use {address(self.node_id, 'load')} PATH")

    def _fail(self, client, exc: Exception) -> None:
        reason = f"kept the running mapper: {exc}"
        log.warning("node '%s': %s", self.node_id, reason)
        self.on_error(exc)
        self._reply(client, "error", reason)

    def close(self) -> None:
        self.listener.close()
