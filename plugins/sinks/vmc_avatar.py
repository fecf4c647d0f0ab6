"""The rest positions VMC bones are sent with: read from the user's avatar, else a standard humanoid's.

EVMC4U (the VMC protocol's reference receiver) sets each received bone's local position by default
(`t.localPosition = pos`), so a bone sent at (0, 0, 0) snaps the head onto the neck's origin and
the eyes into the head's. A bone's rest local position is its node's translation in the avatar
file (relative to its parent, as Unity's transform is): VRM 0.x (`extensions.VRM.humanoid`), VRM
1.0 (`extensions.VRMC_vrm.humanoid`) or a .glb whose nodes are named Neck, Head, LeftEye, RightEye.
glTF is right-handed and Unity left-handed: VRM 0.x models face -Z and are imported with Z
reversed, VRM 1.0 and plain glTF face +Z and are imported with X reversed (UniVRM's conventions),
so both face +Z in Unity with the avatar's left eye at -X.
"""

from __future__ import annotations

import re
from pathlib import Path

from facegraph.plugins.rigs.gltf import read_document

BONES = ("Neck", "Head", "LeftEye", "RightEye")
# A standard adult humanoid in Unity's axes (metres, each relative to its parent bone): the neck
# above the upper chest, the head above the neck, the eyes forward of and above the head's pivot.
STANDARD = {"Neck": (0.0, 0.11, -0.01), "Head": (0.0, 0.09, 0.01),
            "LeftEye": (-0.032, 0.065, 0.075), "RightEye": (0.032, 0.065, 0.075)}
_VRM_NAMES = {"neck": "Neck", "head": "Head", "leftEye": "LeftEye", "rightEye": "RightEye"}


class AvatarError(ValueError):
    """An avatar file that cannot give bone positions (the message names the file and what is missing)."""


def _plain(name: str) -> str:
    return re.sub(r"[^a-z]", "", name.lower())


def _humanoid_nodes(doc: dict) -> tuple[dict[str, int], str]:
    """{VMC bone: node index} and the kind of file ('VRM 0.x', 'VRM 1.0', 'glTF')."""
    extensions = doc.get("extensions") if isinstance(doc.get("extensions"), dict) else {}
    vrm1 = extensions.get("VRMC_vrm")
    if isinstance(vrm1, dict):
        bones = (vrm1.get("humanoid") or {}).get("humanBones") or {}
        if isinstance(bones, dict):
            return ({_VRM_NAMES[k]: v.get("node") for k, v in bones.items()
                     if k in _VRM_NAMES and isinstance(v, dict)}, "VRM 1.0")
    vrm0 = extensions.get("VRM")
    if isinstance(vrm0, dict):
        bones = (vrm0.get("humanoid") or {}).get("humanBones") or []
        if isinstance(bones, list):
            return ({_VRM_NAMES[b["bone"]]: b.get("node") for b in bones
                     if isinstance(b, dict) and b.get("bone") in _VRM_NAMES}, "VRM 0.x")
    nodes = doc.get("nodes") if isinstance(doc.get("nodes"), list) else []
    wanted = {_plain(b): b for b in BONES}
    return ({wanted[_plain(str(n.get("name", "")))]: i for i, n in enumerate(nodes)
             if isinstance(n, dict) and _plain(str(n.get("name", ""))) in wanted}, "glTF")


def rest_positions(path: str | Path) -> tuple[dict[str, tuple[float, float, float]], str]:
    """Each VMC bone's rest local position in Unity's axes, and a line saying where they came from.

    Bones the file lacks take the standard humanoid's (the line names them); RigError for an
    unreadable file, AvatarError for one with none of the four bones.
    """
    doc = read_document(path)
    found, kind = _humanoid_nodes(doc)
    nodes = doc.get("nodes") if isinstance(doc.get("nodes"), list) else []
    positions: dict[str, tuple[float, float, float]] = {}
    for bone, index in found.items():
        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < len(nodes):
            continue
        node = nodes[index] if isinstance(nodes[index], dict) else {}
        t = node.get("translation", [0.0, 0.0, 0.0])
        if not (isinstance(t, list) and len(t) == 3 and all(isinstance(v, (int, float)) for v in t)):
            continue
        x, y, z = (float(v) for v in t)
        positions[bone] = (x, y, -z) if kind == "VRM 0.x" else (-x, y, z)
    if not positions:
        raise AvatarError(f"{path}: no Neck, Head, LeftEye or RightEye bone found ({kind}): expected a VRM "
                          f"humanoid or nodes with those names")
    missing = [b for b in BONES if b not in positions]
    for bone in missing:
        positions[bone] = STANDARD[bone]
    note = f"bone rest positions from {Path(path).name} ({kind})"
    if missing:
        note += f"; {', '.join(missing)} from a standard humanoid"
    return positions, note
