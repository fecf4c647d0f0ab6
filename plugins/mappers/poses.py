"""The calibration routine's prompted poses, chosen from a rig's shapes.

Each pose is one a person can hold for two seconds, worded as a prompt, and named by the
ARKit coefficients it moves; a rig shape joins a pose when every ARKit name the shape
carries (rig.yaml `arkit:`) is among the pose's, so facs50's AU6 (cheekSquint + eyeSquint)
joins "squint" and its AU13 (mouthSmile + cheekPuff) joins no pose. A pose none of the rig's
shapes join is left out. A rig without ARKit names gets its own shapes, one pose each (up to
MAX_POSES), prompted by name.
"""

from __future__ import annotations

from dataclasses import dataclass

MAX_POSES = 15

# (name, prompt, ARKit names): the order the routine asks them in (big, easy movements first)
CATALOGUE: tuple[tuple[str, str, frozenset[str]], ...] = tuple((name, prompt, frozenset(arkit)) for name, prompt, arkit in (
    ("jaw open", "Open your mouth wide, jaw dropped", ("jawOpen",)),
    ("smile", "Smile broadly, both corners up", ("mouthSmileLeft", "mouthSmileRight")),
    ("brows up", "Raise both eyebrows as high as they go", ("browInnerUp", "browOuterUpLeft", "browOuterUpRight")),
    ("frown", "Pull both mouth corners down", ("mouthFrownLeft", "mouthFrownRight")),
    ("brows together", "Knit your brows down and together", ("browDownLeft", "browDownRight")),
    ("eyes closed", "Close both eyes gently", ("eyeBlinkLeft", "eyeBlinkRight")),
    ("eyes wide", "Open your eyes wide", ("eyeWideLeft", "eyeWideRight")),
    ("squint", "Squint, cheeks raised", ("eyeSquintLeft", "eyeSquintRight", "cheekSquintLeft", "cheekSquintRight")),
    ("pucker", "Pucker your lips as for a kiss", ("mouthPucker",)),
    ("funnel", "Round your lips as for 'oo', mouth a little open", ("mouthFunnel",)),
    ("mouth left", "Push your closed mouth to your left", ("mouthLeft",)),
    ("mouth right", "Push your closed mouth to your right", ("mouthRight",)),
    ("cheek puff", "Puff out both cheeks with air", ("cheekPuff",)),
    ("lips pressed", "Press your lips together firmly", ("mouthPressLeft", "mouthPressRight")),
    ("sneer", "Wrinkle your nose, upper lip raised", ("noseSneerLeft", "noseSneerRight")),
))


@dataclass(frozen=True)
class Pose:
    """One prompt: its name, the words shown, and the rig shapes it asks for (names and indices)."""

    name: str
    prompt: str
    shapes: tuple[str, ...]
    indices: tuple[int, ...]

    def weights(self, count: int, value: float = 0.8) -> list[float]:
        """The rig making this pose (for the preview's 3D view)."""
        out = [0.0] * count
        for i in self.indices:
            out[i] = value
        return out


def poses_for(shapes) -> list[Pose]:
    """The routine's poses for a rig's `shapes` (rig.Shape), at most MAX_POSES."""
    names = [s.name for s in shapes]
    poses = []
    for name, prompt, arkit in CATALOGUE:
        members = [i for i, s in enumerate(shapes) if s.arkit and set(s.arkit) <= arkit]
        if members:
            poses.append(Pose(name, prompt, tuple(names[i] for i in members), tuple(members)))
    if not poses:
        poses = [Pose(s.name, f"Make the face '{s.name}'" + (f" ({s.doc})" if s.doc else ""), (s.name,), (i,))
                 for i, s in enumerate(shapes)]
    return poses[:MAX_POSES]
