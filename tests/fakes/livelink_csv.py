"""Live Link Face CSV takes as Epic's importer reads them: the export header and the importer's rules."""

from __future__ import annotations


# Typed from a Live Link Face export header (see /work/notes/protocols.md section 2), not from the module.
LLF_HEADER = (
    "Timecode,BlendShapeCount,EyeBlinkLeft,EyeLookDownLeft,EyeLookInLeft,EyeLookOutLeft,EyeLookUpLeft,"
    "EyeSquintLeft,EyeWideLeft,EyeBlinkRight,EyeLookDownRight,EyeLookInRight,EyeLookOutRight,EyeLookUpRight,"
    "EyeSquintRight,EyeWideRight,JawForward,JawRight,JawLeft,JawOpen,MouthClose,MouthFunnel,MouthPucker,"
    "MouthRight,MouthLeft,MouthSmileLeft,MouthSmileRight,MouthFrownLeft,MouthFrownRight,MouthDimpleLeft,"
    "MouthDimpleRight,MouthStretchLeft,MouthStretchRight,MouthRollLower,MouthRollUpper,MouthShrugLower,"
    "MouthShrugUpper,MouthPressLeft,MouthPressRight,MouthLowerDownLeft,MouthLowerDownRight,MouthUpperUpLeft,"
    "MouthUpperUpRight,BrowDownLeft,BrowDownRight,BrowInnerUp,BrowOuterUpLeft,BrowOuterUpRight,CheekPuff,"
    "CheekSquintLeft,CheekSquintRight,NoseSneerLeft,NoseSneerRight,TongueOut,HeadYaw,HeadPitch,HeadRoll,"
    "LeftEyeYaw,LeftEyePitch,LeftEyeRoll,RightEyeYaw,RightEyePitch,RightEyeRoll")


def read_like_epic(path):
    """Epic's LiveLinkFaceImporter rules: Timecode and BlendShapeCount first, equal field counts
    (empty fields dropped), hh:mm:ss:frame.sub with fps 60 if any frame > 30 else 30."""
    lines = path.read_text().splitlines()
    header = [f for f in lines[0].split(",") if f]
    assert header[0] == "Timecode" and header[1].lower() == "blendshapecount"
    rows = [[f for f in line.split(",") if f] for line in lines[1:]]
    assert all(len(r) == len(header) for r in rows)
    stamps = [tuple(float(x) for x in r[0].split(":")) for r in rows]
    assert all(len(s) == 4 for s in stamps)
    fps = 60 if any(s[3] > 30 for s in stamps) else 30
    seconds = [h * 3600 + m * 60 + s + f / fps for h, m, s, f in stamps]
    return header, rows, seconds
