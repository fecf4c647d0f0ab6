"""A fake VTube Studio plugin API server that checks requests against the public API's schema.

Behaviour (github.com/DenchiSoft/VTubeStudio README "API Details", Files/ErrorID.cs):

- WebSocket on 127.0.0.1 (port 0 = any free port); text messages, one JSON object each.
- Every request needs apiName "VTubeStudioPublicAPI" (else APIError 3), apiVersion "1.0" (4), a
  requestID of 1-64 ASCII characters (5) and a messageType (6; unknown types 7); invalid JSON is
  error 2. Each answer echoes the requestID, carries a timestamp and `<Type>Response` (or APIError
  with data.errorID and data.message). Every violation is also recorded in `violations`.
- AuthenticationTokenRequest: pluginName/pluginDeveloper 3-32 characters (52/53); with
  `approve` True a new token is issued, else APIError 50 (the user clicked "Deny").
- AuthenticationRequest: names and a token issued to them -> authenticated true for this
  session; a token it does not know (or a revoked one) -> authenticated false (the README's rule),
  or with wrong_token="error" an APIError 50 (as for requests after a revocation).
- Any other request on a session that is not authenticated -> APIError 8.
- InjectParameterDataRequest: parameterValues a non-empty list (450) of {id: a default parameter
  (453), value: a finite number in [-1e6, 1e6] (451), weight optional in [0, 1] (452)}; mode
  "set"/"add" (455); faceFound optional bool. Each accepted one is appended to `injections`.
- revoke(): forgets every token; later requests on sessions that were authenticated get APIError
  50, as when the user revokes the plugin in VTube Studio.
- stop()/start()/restart(): the app closing and starting again on the same port (sessions are
  lost; issued tokens survive, as VTube Studio keeps its allowed plugins).
- send_malformed(text): the next answer is preceded by that text (a peer's malformed message).
- reply_delay: seconds before each InjectParameterDataRequest is answered (a slow VTube Studio).
"""

from __future__ import annotations

import json
import math
import threading
import time
import uuid

from websockets.exceptions import ConnectionClosed
from websockets.sync.server import ServerConnection, serve

from tests.fakes.restartable import Restartable

API_NAME, API_VERSION = "VTubeStudioPublicAPI", "1.0"
DEFAULT_PARAMETERS = frozenset({
    "FacePositionX", "FacePositionY", "FacePositionZ", "FaceAngleX", "FaceAngleY", "FaceAngleZ",
    "MouthSmile", "MouthOpen", "Brows", "TongueOut", "EyeOpenLeft", "EyeOpenRight", "EyeLeftX", "EyeLeftY",
    "EyeRightX", "EyeRightY", "CheekPuff", "FaceAngry", "BrowLeftY", "BrowRightY", "MouthX", "MousePositionX",
    "MousePositionY", "VoiceVolume", "VoiceFrequency", "VoiceVolumePlusMouthOpen", "VoiceFrequencyPlusMouthSmile",
})
KNOWN_TYPES = frozenset({"APIStateRequest", "AuthenticationTokenRequest", "AuthenticationRequest",
                         "InjectParameterDataRequest", "StatisticsRequest", "InputParameterListRequest"})


def _reject_constant(name: str):
    raise ValueError(f"{name} is not JSON")  # NaN/Infinity: the API's JSON has no such numbers


class FakeVTubeStudio(Restartable):
    def __init__(self, approve: bool = True, port: int = 0, wrong_token: str = "false", reply_delay: float = 0.0):
        self.approve, self.port, self.wrong_token, self.reply_delay = approve, port, wrong_token, reply_delay
        self.tokens: dict[str, tuple[str, str]] = {}
        self.injections: list[dict] = []
        self.requests: list[str] = []          # messageType of every request, in order
        self.violations: list[str] = []
        self.token_requests = 0
        self.connections_seen = 0
        self.lock = threading.Lock()
        self._malformed: list[str] = []
        self._server = None
        self._thread: threading.Thread | None = None
        self.revocations = 0

    # --- lifecycle -----------------------------------------------------------------------------
    def start(self) -> "FakeVTubeStudio":
        self._server = serve(self._handle, "127.0.0.1", self.port, compression=None)
        self.port = self._server.socket.getsockname()[1]
        self._thread = threading.Thread(target=self._server.serve_forever, daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        if self._server is not None:
            self._server.shutdown()
            self._thread.join(timeout=5)
            self._server = None

    # --- hooks ---------------------------------------------------------------------------------
    def revoke(self) -> None:
        with self.lock:
            self.tokens.clear()
            self.revocations += 1  # every session authenticated before now is revoked

    def send_malformed(self, text: str) -> None:
        with self.lock:
            self._malformed.append(text)

    def count(self, message_type: str) -> int:
        with self.lock:
            return self.requests.count(message_type)

    # --- protocol ------------------------------------------------------------------------------
    def _handle(self, ws: ServerConnection) -> None:
        with self.lock:
            self.connections_seen += 1
        session = {"authenticated": False, "generation": self.revocations}
        try:
            for raw in ws:
                reply = self._answer(raw, session)
                with self.lock:
                    extra, self._malformed = self._malformed, []
                for text in extra:
                    ws.send(text)
                ws.send(json.dumps(reply))
        except ConnectionClosed:
            pass

    def _violation(self, text: str) -> None:
        with self.lock:
            self.violations.append(text)

    @staticmethod
    def _message(request_id: str, message_type: str, data: dict) -> dict:
        return {"apiName": API_NAME, "apiVersion": API_VERSION, "timestamp": int(time.time() * 1000),
                "requestID": request_id, "messageType": message_type, "data": data}

    def _error(self, request_id: str, error_id: int, text: str, violation: bool = True) -> dict:
        if violation:
            self._violation(f"{error_id}: {text}")
        return self._message(request_id, "APIError", {"errorID": error_id, "message": text})

    def _answer(self, raw, session: dict) -> dict:
        try:
            request = json.loads(raw, parse_constant=_reject_constant)
        except ValueError as exc:
            return self._error(str(uuid.uuid4()), 2, f"invalid JSON: {exc}")
        if not isinstance(request, dict):
            return self._error(str(uuid.uuid4()), 2, "not a JSON object")
        request_id = request.get("requestID", str(uuid.uuid4()))
        if not isinstance(request_id, str) or not 1 <= len(request_id) <= 64 or not request_id.isascii():
            return self._error(str(uuid.uuid4()), 5, f"requestID {request_id!r} invalid")
        if request.get("apiName") != API_NAME:
            return self._error(request_id, 3, f"apiName {request.get('apiName')!r}")
        if request.get("apiVersion") != API_VERSION:
            return self._error(request_id, 4, f"apiVersion {request.get('apiVersion')!r}")
        message_type = request.get("messageType")
        if not isinstance(message_type, str) or not message_type:
            return self._error(request_id, 6, "messageType missing")
        if message_type not in KNOWN_TYPES:
            return self._error(request_id, 7, f"messageType {message_type!r} unknown")
        data = request.get("data") or {}
        if not isinstance(data, dict):
            return self._error(request_id, 2, "data is not an object")
        with self.lock:
            self.requests.append(message_type)
        response = message_type[:-len("Request")] + "Response"
        if message_type == "APIStateRequest":
            return self._message(request_id, response, {"active": True, "vTubeStudioVersion": "1.28.0",
                                                        "currentSessionAuthenticated": session["authenticated"]})
        if message_type == "AuthenticationTokenRequest":
            return self._token(request_id, response, data)
        if message_type == "AuthenticationRequest":
            return self._authenticate(request_id, response, data, session)
        if session["authenticated"] and session["generation"] < self.revocations:
            session["authenticated"] = False
            return self._error(request_id, 50, "User has revoked API access for your plugin.", violation=False)
        if not session["authenticated"]:
            return self._error(request_id, 8, "This request requires authentication.")
        if message_type == "InjectParameterDataRequest":
            time.sleep(self.reply_delay)  # a busy VTube Studio
            return self._inject(request_id, response, data)
        return self._message(request_id, response, {})

    def _names_ok(self, request_id: str, data: dict) -> dict | None:
        for key, error_id in (("pluginName", 52), ("pluginDeveloper", 53)):
            value = data.get(key)
            if not isinstance(value, str) or not 3 <= len(value) <= 32:
                return self._error(request_id, error_id, f"{key} {value!r} invalid")
        return None

    def _token(self, request_id: str, response: str, data: dict) -> dict:
        with self.lock:
            self.token_requests += 1
        problem = self._names_ok(request_id, data)
        if problem:
            return problem
        if not self.approve:
            return self._error(request_id, 50, "User has denied API access for your plugin.", violation=False)
        token = uuid.uuid4().hex
        with self.lock:
            self.tokens[token] = (data["pluginName"], data["pluginDeveloper"])
        return self._message(request_id, response, {"authenticationToken": token})

    def _authenticate(self, request_id: str, response: str, data: dict, session: dict) -> dict:
        if not isinstance(data.get("authenticationToken"), str) or not data["authenticationToken"]:
            return self._error(request_id, 100, "authenticationToken missing")
        if not isinstance(data.get("pluginName"), str):
            return self._error(request_id, 101, "pluginName missing")
        if not isinstance(data.get("pluginDeveloper"), str):
            return self._error(request_id, 102, "pluginDeveloper missing")
        with self.lock:
            owner = self.tokens.get(data["authenticationToken"])
        ok = owner == (data["pluginName"], data["pluginDeveloper"])
        if not ok and self.wrong_token == "error":
            session["authenticated"] = False
            return self._error(request_id, 50, "Token invalid or revoked.", violation=False)
        session["authenticated"], session["generation"] = ok, self.revocations
        reason = "Token valid." if ok else "Token invalid."
        return self._message(request_id, response, {"authenticated": ok, "reason": reason})

    def _inject(self, request_id: str, response: str, data: dict) -> dict:
        mode = data.get("mode", "set")
        if mode not in ("set", "add"):
            return self._error(request_id, 455, f"mode {mode!r}")
        if "faceFound" in data and not isinstance(data["faceFound"], bool):
            return self._error(request_id, 450, "faceFound is not a bool")
        values = data.get("parameterValues")
        if not isinstance(values, list) or not values:
            return self._error(request_id, 450, "no parameterValues")
        for item in values:
            if not isinstance(item, dict) or item.get("id") not in DEFAULT_PARAMETERS:
                return self._error(request_id, 453, f"parameter {item!r} not found")
            value = item.get("value")
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                    or abs(value) > 1e6:
                return self._error(request_id, 451, f"value {value!r} of {item['id']} invalid")
            weight = item.get("weight", 1.0)
            if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not 0 <= weight <= 1:
                return self._error(request_id, 452, f"weight {weight!r} invalid")
        with self.lock:
            self.injections.append(data)
        return self._message(request_id, response, {})
