"""A receiving app of the iFacialMocap protocol, written from its published format: request, then parse the stream."""

from __future__ import annotations

import re
import socket
import time


REQUEST = b"iFacialMocap_sahuasouryya9218sauhuiayeta91555dy3719"


_ENTRY = re.compile(r"^([A-Za-z]+(?:_[LR])?)([-&])(\d{1,3})$")


_FLOAT = r"-?\d+(?:\.\d+)?(?:[eE]-?\d+)?"


_ANGLES = re.compile(rf"^(head|rightEye|leftEye)#({_FLOAT}(?:,{_FLOAT})*)$")


def parse(text: str, separator: str = "-") -> dict:
    """The app's text -> {"shapes": {name: int}, "head": [6 floats], "rightEye": [3], "leftEye": [3]}."""
    assert text.endswith("|") and text.count("=") == 1, text[-80:]
    shapes_part, angles_part = text.split("=")
    shapes = {}
    for entry in shapes_part.split("|")[:-1]:
        m = _ENTRY.match(entry)
        assert m and m.group(2) == separator, entry
        value = int(m.group(3))
        assert 0 <= value <= 100
        shapes[m.group(1)] = value
    angles = {}
    for entry in angles_part.split("|")[:-1]:
        m = _ANGLES.match(entry)
        assert m, entry
        angles[m.group(1)] = [float(v) for v in m.group(2).split(",")]
    assert len(angles["head"]) == 6 and len(angles["rightEye"]) == 3 and len(angles["leftEye"]) == 3
    return {"shapes": shapes, **angles}


class FakeReceiver:
    """A receiving app: a socket for the stream; requests go to the phone's port from it."""

    def __init__(self, phone_port: int, port: int = 0):
        self.phone = ("127.0.0.1", phone_port)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.port = self.sock.getsockname()[1]
        self.sock.settimeout(5)

    def request(self, data: bytes = REQUEST) -> None:
        self.sock.sendto(data, self.phone)

    def frames(self, count: int, separator: str = "-", timeout: float = 10.0) -> list[dict]:
        out, deadline = [], time.monotonic() + timeout
        while len(out) < count:
            assert time.monotonic() < deadline, f"{len(out)} of {count} frames"
            try:
                data = self.sock.recv(65536)
            except TimeoutError:
                continue
            out.append(parse(data.decode("ascii"), separator))
        return out

    def close(self):
        self.sock.close()
