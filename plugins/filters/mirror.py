"""filter.mirror: swaps left/right shape pairs and mirrors the head pose, for mirror-view puppetry."""

from __future__ import annotations

import dataclasses
import re

import numpy as np

from facegraph.engine import ConfigError, Field, Schema
from facegraph.values.face import Gaze
from facegraph.values.weights import Weights

from facegraph.plugins.filters.channels import ChannelFilter
from facegraph.values.pose import mirror_pose

# Side markers, tried in order; the last occurrence in a name is the one swapped
# (ARKit "eyeBlinkLeft", Blender "brow_L" / "brow.L", lower-case "left").
_SIDES = (("Left", "Right"), ("left", "right"), ("LEFT", "RIGHT"), ("_L", "_R"), (".L", ".R"), ("_l", "_r"),
          (".l", ".r"))
_SWAP = {a: b for pair in _SIDES for a, b in (pair, pair[::-1])}
_MARKER = re.compile("|".join(re.escape(m) for m in sorted(_SWAP, key=len, reverse=True)))


def mirror_name(name: str) -> str | None:
    """`name` with its last side marker swapped (eyeBlinkLeft -> eyeBlinkRight), or None."""
    found = list(_MARKER.finditer(name))
    if not found:
        return None
    m = found[-1]
    if m.group() in ("_L", "_R", ".L", ".R", "_l", "_r", ".l", ".r") and m.end() != len(name) \
            and name[m.end()].isalnum():
        return None  # "_Lip" is not a side marker; short markers must end the name or a word
    return name[:m.start()] + _SWAP[m.group()] + name[m.end():]


def mirror_permutation(names: tuple[str, ...], extra_pairs: list[list[str]] | None = None) -> np.ndarray:
    """Index array p with out[i] = in[p[i]]: every name whose mirror is present takes its partner's value."""
    index = {name: i for i, name in enumerate(names)}
    perm = np.arange(len(names))
    partners = {}
    for name in names:
        other = mirror_name(name)
        if other is not None and other in index:
            partners[name] = other
    for a, b in extra_pairs or []:
        if a in index and b in index:
            partners[a], partners[b] = b, a
    for name, other in partners.items():
        perm[index[name]] = index[other]
    return perm


def _check_pairs(pairs: list) -> str | None:
    for pair in pairs:
        if not (isinstance(pair, list) and len(pair) == 2 and all(isinstance(n, str) for n in pair)):
            return f"expected a list of [left_name, right_name] pairs, found {pair!r}"
    return None


class MirrorFilter(ChannelFilter):
    """Swaps Left/Right shape pairs and mirrors yaw/roll, so the avatar moves like a mirror image.

    Pairs are found by name: Left/Right (ARKit), left/right, _L/_R, .L/.R at the end of a
    word; `pairs` adds explicit ones. Names without a partner pass unchanged. With `pose`
    (default) the head pose (of an Expression, or kept on Weights) is mirrored too: yaw and roll
change sign, pitch stays; a Weights' gaze swaps eyes and its yaw changes sign.
    """

    type_name = "filter.mirror"
    chainable = True   # cheap, never blocks: may run on the thread of the node before it
    config_schema = Schema(
        pose=Field(bool, True, "mirror the head pose (yaw, roll, x translation)"),
        pairs=Field(list, [], "extra [name, name] pairs to swap", check=_check_pairs),
    )

    @classmethod
    def check_config(cls, config) -> None:
        seen = set()
        for a, b in config.pairs:
            if a == b or a in seen or b in seen:
                raise ConfigError("pairs", f"each name may appear in one pair only, found {[a, b]!r}")
            seen.update((a, b))

    def open(self, ctx) -> None:
        super().open(ctx)
        self.perms: dict[tuple[str, ...], np.ndarray] = {}

    def filter_track(self, key, names, values, pose, t):
        perm = self.perms.get(names)
        if perm is None:
            perm = self.perms[names] = mirror_permutation(names, self.config.pairs)
        if pose is not None and self.config.pose:
            pose = mirror_pose(pose)
        return np.asarray(values)[perm], pose

    def process(self, packets):
        out = super().process(packets)
        if isinstance(out, Weights) and out.gaze is not None and self.config.pose:
            g = out.gaze  # the eyes swap sides and look the other way sideways
            out = dataclasses.replace(out, gaze=Gaze(-g.right_yaw, g.right_pitch, -g.left_yaw, g.left_pitch))
        return out
