"""A Live Link Face datagram decoder written from Unreal's receiver (not from our encoder)."""

from __future__ import annotations

import struct


# Unreal's EARFaceBlendShape (ARKit's enum order), then the 9 angles: typed here, independently.
EAR_ORDER = """EyeBlinkLeft EyeLookDownLeft EyeLookInLeft EyeLookOutLeft EyeLookUpLeft EyeSquintLeft EyeWideLeft
EyeBlinkRight EyeLookDownRight EyeLookInRight EyeLookOutRight EyeLookUpRight EyeSquintRight EyeWideRight
JawForward JawLeft JawRight JawOpen MouthClose MouthFunnel MouthPucker MouthLeft MouthRight MouthSmileLeft
MouthSmileRight MouthFrownLeft MouthFrownRight MouthDimpleLeft MouthDimpleRight MouthStretchLeft
MouthStretchRight MouthRollLower MouthRollUpper MouthShrugLower MouthShrugUpper MouthPressLeft MouthPressRight
MouthLowerDownLeft MouthLowerDownRight MouthUpperUpLeft MouthUpperUpRight BrowDownLeft BrowDownRight
BrowInnerUp BrowOuterUpLeft BrowOuterUpRight CheekPuff CheekSquintLeft CheekSquintRight NoseSneerLeft
NoseSneerRight TongueOut HeadYaw HeadPitch HeadRoll LeftEyeYaw LeftEyePitch LeftEyeRoll RightEyeYaw
RightEyePitch RightEyeRoll""".split()


def decode(data: bytes) -> dict:
    """A Live Link Face datagram -> dict; raises on any byte left over or missing."""
    at = 0

    def take(fmt):
        nonlocal at
        values = struct.unpack_from(fmt, data, at)
        at += struct.calcsize(fmt)
        return values

    (version,) = take(">B")
    (n,) = take(">i")
    device = data[at:at + n].decode("utf-8")
    at += n
    (n,) = take(">i")
    subject = data[at:at + n].decode("utf-8")
    at += n
    frame, sub, num, den = take(">ifii")
    out = {"version": version, "device": device, "subject": subject, "frame": frame, "sub": sub,
           "rate": (num, den), "values": None}
    if at < len(data):
        (count,) = take(">B")
        out["values"] = dict(zip(EAR_ORDER, take(f">{count}f")))
        assert count == 61
    assert at == len(data), f"{len(data) - at} bytes left over"
    return out
