"""VTube Studio's public plugin API over a WebSocket: the message envelope, the token file, one session.

The API (github.com/DenchiSoft/VTubeStudio, README "API Details"): every message is a JSON text
with apiName "VTubeStudioPublicAPI", apiVersion "1.0", a requestID (1-64 ASCII characters, echoed
in the response) and a messageType; VTube Studio answers each request with `<Type>Response` or
`APIError` (data.errorID, data.message). A plugin asks once for a token
(AuthenticationTokenRequest: the user clicks "Allow" in VTube Studio), keeps it, and sends it in
an AuthenticationRequest on every new connection; `authenticated: false` there means the token
is unknown or was revoked, and a new one has to be requested.

The session is synchronous (websockets.sync.client) and meant for one helper thread: a graph
node never waits on it.
"""

from __future__ import annotations

import inspect
import json
import logging
import os
import time
from pathlib import Path
from typing import Any

from websockets.exceptions import ConnectionClosed, InvalidHandshake, InvalidURI
from websockets.sync.client import ClientConnection, connect

from facegraph.engine.files import read_text_limited

log = logging.getLogger("facegraph")

MAX_TOKEN_BYTES = 64 * 1024   # a token file is ~200 bytes
# websockets >= 17 asks for connect() as a context manager unless legacy=True opts into a plain connection
_CONNECT_OPTIONS = {"legacy": True} if "legacy" in inspect.signature(connect).parameters else {}

API_NAME, API_VERSION = "VTubeStudioPublicAPI", "1.0"
# ErrorID.cs: the ones a parameter-feeding plugin reacts to
TOKEN_DENIED = 50                  # the user clicked "Deny", or revoked the plugin's access later
REQUIRES_AUTHENTICATION = 8        # the session is not (or no longer) authenticated
TOKEN_REQUEST_ONGOING = 51


class VtsUnavailable(ConnectionError):
    """VTube Studio is not reachable, closed the connection or did not answer in time."""


class VtsApiError(RuntimeError):
    """VTube Studio answered a request with an APIError."""

    def __init__(self, request_type: str, error_id: int, message: str):
        super().__init__(f"{request_type}: APIError {error_id}: {message}")
        self.request_type, self.error_id, self.message = request_type, error_id, message


class VtsAuthError(RuntimeError):
    """No token: the user denied access (`denied`), or never answered VTube Studio's popup."""

    def __init__(self, text: str, denied: bool = False):
        super().__init__(text)
        self.denied = denied


def envelope(message_type: str, request_id: str, data: dict | None = None) -> dict:
    """A request in the API's envelope."""
    message: dict[str, Any] = {"apiName": API_NAME, "apiVersion": API_VERSION, "requestID": request_id,
                               "messageType": message_type}
    if data is not None:
        message["data"] = data
    return message


def parse_response(text: str | bytes) -> dict:
    """A response as a dict; ValueError for anything that is not a well-formed API message."""
    if isinstance(text, bytes):
        text = text.decode("utf-8")  # UnicodeDecodeError is a ValueError
    try:
        message = json.loads(text)
    except RecursionError:   # 100,000 nested arrays: malformed like any other, never the helper thread's end
        raise ValueError("nested too deep: not an API message") from None
    if not isinstance(message, dict):
        raise ValueError(f"expected a JSON object, found {type(message).__name__}")
    if message.get("apiName") != API_NAME:
        raise ValueError(f"apiName {message.get('apiName')!r}, expected {API_NAME!r}")
    if not isinstance(message.get("messageType"), str) or not isinstance(message.get("requestID"), str):
        raise ValueError("messageType and requestID must be strings")
    data = message.get("data", {})
    if data is None:
        message["data"] = {}
    elif not isinstance(data, dict):
        raise ValueError(f"data must be an object, found {type(data).__name__}")
    return message


class TokenStore:
    """The plugin's token in a small JSON file in the user's folder, readable by the user only.

    Holds {pluginName, pluginDeveloper, authenticationToken}; a file written for another plugin
    name or developer counts as no token (VTube Studio ties a token to both).
    """

    def __init__(self, path: Path, plugin_name: str, plugin_developer: str):
        self.path, self.name, self.developer = Path(path), plugin_name, plugin_developer
        self._warned = False

    def load(self) -> str | None:
        try:
            mode = self.path.stat().st_mode & 0o777
            data = json.loads(read_text_limited(self.path, MAX_TOKEN_BYTES, "token file"))
        except (OSError, ValueError, RecursionError):   # a FIFO, /dev/zero, a file in the path: no token
            return None
        if os.name == "posix" and mode & 0o077 and not self._warned:
            self._warned = True
            log.warning("%s is readable by others (mode %o): whoever reads it can drive VTube Studio as facegraph; "
                        "run chmod 600 on it", self.path, mode)
        if not isinstance(data, dict) or data.get("pluginName") != self.name \
                or data.get("pluginDeveloper") != self.developer:
            return None
        token = data.get("authenticationToken")
        return token if isinstance(token, str) and token else None

    def save(self, token: str) -> None:
        """Write the token 0600; a path that cannot hold it (a file in the way, /dev/zero) is logged, not fatal:
        VTube Studio then asks again next run."""
        try:
            self._write(token)
        except OSError as exc:
            log.error("cannot store the VTube Studio token in %s: %s; it is used for this run only (VTube Studio "
                      "will ask again next run; set token_file)", self.path, exc.strerror or exc)

    def _write(self, token: str) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        text = json.dumps({"pluginName": self.name, "pluginDeveloper": self.developer,
                           "authenticationToken": token})
        # created 0600 before anything is written (a no-op mode on Windows, which has no such bits)
        fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        try:
            os.chmod(self.path, 0o600)  # an existing file keeps its old mode through os.open
        except OSError:
            pass

    def forget(self) -> None:
        try:
            self.path.unlink()
        except FileNotFoundError:
            pass


class Session:
    """One WebSocket connection to VTube Studio: connect, authenticate, send requests in lock-step.

    `malformed` counts peer messages that were not API messages (each kind logged once, then
    ignored); responses to other request IDs (e.g. events) are skipped.
    """

    def __init__(self, url: str, plugin_name: str, plugin_developer: str, tokens: TokenStore,
                 reply_timeout: float, approval_timeout: float, node_id: str = "vtubestudio"):
        self.url, self.name, self.developer, self.tokens = url, plugin_name, plugin_developer, tokens
        self.reply_timeout, self.approval_timeout, self.node_id = reply_timeout, approval_timeout, node_id
        self.ws: ClientConnection | None = None
        self.malformed = 0
        self.token_requests = 0
        self._counter = 0
        self._seen_malformed: set[str] = set()

    # --- transport -----------------------------------------------------------------------------
    def connect(self) -> None:
        self.close()
        try:
            self.ws = connect(self.url, open_timeout=min(2.0, self.reply_timeout), close_timeout=0.2,
                              max_size=2 ** 20, compression=None, **_CONNECT_OPTIONS)
        except (OSError, InvalidHandshake, InvalidURI, TimeoutError) as exc:
            raise VtsUnavailable(f"cannot connect to {self.url}: {exc}") from None

    def close(self) -> None:
        if self.ws is not None:
            try:
                self.ws.close()
            except Exception:  # a half-dead socket may raise anything on close; it is gone either way
                pass
            self.ws = None

    @property
    def connected(self) -> bool:
        return self.ws is not None

    def _next_id(self, prefix: str) -> str:
        self._counter += 1
        return f"fg-{prefix}-{self._counter}"

    def _malformed(self, problem: str, raw: Any) -> None:
        self.malformed += 1
        if problem not in self._seen_malformed:
            self._seen_malformed.add(problem)
            log.warning("sink '%s': ignoring a malformed message from VTube Studio (%s): %.120r "
                        "(logged once per kind)", self.node_id, problem, raw)

    def request(self, message_type: str, data: dict | None = None, timeout: float | None = None,
                prefix: str = "rq") -> dict:
        """Send one request and return its response's data; raises VtsApiError or VtsUnavailable."""
        if self.ws is None:
            raise VtsUnavailable("not connected")
        request_id = self._next_id(prefix)
        text = json.dumps(envelope(message_type, request_id, data), separators=(",", ":"), allow_nan=False)
        deadline = time.monotonic() + (self.reply_timeout if timeout is None else timeout)
        try:
            self.ws.send(text)
            while True:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError
                raw = self.ws.recv(timeout=left)
                try:
                    reply = parse_response(raw)
                except ValueError as exc:
                    self._malformed(str(exc).split(":")[0][:60], raw)
                    continue
                if reply["requestID"] != request_id:
                    continue  # an event or a late answer to an earlier request
                if reply["messageType"] == "APIError":
                    info = reply["data"]
                    error_id = info.get("errorID")
                    raise VtsApiError(message_type, error_id if isinstance(error_id, int) else -1,
                                      str(info.get("message", "")))
                return reply["data"]
        except TimeoutError:
            self.close()
            raise VtsUnavailable(f"{message_type}: no answer within the timeout") from None
        except (ConnectionClosed, OSError) as exc:
            self.close()
            raise VtsUnavailable(f"connection lost: {exc}") from None

    # --- authentication ------------------------------------------------------------------------
    def request_token(self) -> str:
        """Ask VTube Studio for a token (the user approves a popup) and store it."""
        self.token_requests += 1
        log.warning("sink '%s': asking VTube Studio for plugin access: click \"Allow\" in its popup "
                    "(plugin %r by %r)", self.node_id, self.name, self.developer)
        try:
            data = self.request("AuthenticationTokenRequest",
                                {"pluginName": self.name, "pluginDeveloper": self.developer},
                                timeout=self.approval_timeout, prefix="token")
        except VtsApiError as exc:
            raise VtsAuthError(f"VTube Studio refused a token ({exc.message or exc.error_id})",
                               denied=exc.error_id == TOKEN_DENIED) from None
        token = data.get("authenticationToken")
        if not isinstance(token, str) or not token:
            raise VtsAuthError("VTube Studio's token response carries no authenticationToken")
        self.tokens.save(token)
        return token

    def authenticate(self) -> None:
        """Authenticate this connection: the stored token, else (or when refused) a new one."""
        token = self.tokens.load()
        fresh = token is None
        if fresh:
            token = self.request_token()
        while True:
            try:
                data = self.request("AuthenticationRequest", {"pluginName": self.name,
                                                              "pluginDeveloper": self.developer,
                                                              "authenticationToken": token}, prefix="auth")
                ok = data.get("authenticated") is True
            except VtsApiError as exc:
                log.warning("sink '%s': VTube Studio refused the authentication: %s", self.node_id, exc)
                ok = False
            if ok:
                return
            if fresh:
                raise VtsAuthError("VTube Studio did not accept the token it had just issued")
            log.warning("sink '%s': the stored VTube Studio token is no longer valid (revoked?); "
                        "requesting a new one", self.node_id)
            self.tokens.forget()
            token, fresh = self.request_token(), True
