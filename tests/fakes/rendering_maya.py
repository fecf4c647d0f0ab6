"""A fake Maya that renders: FakeCmds plus playblast/lookThru, drawing frames with the built-in renderer.

    server = rendering_maya_server(rig)      # a FakeMayaServer (real command-port protocol)
    with server: ...                         # `facegraph rig train --renderer maya --maya-port server.port`

setAttr records the blendShape weights (by alias, as Maya does); playblast(completeFilename=...,
format='image', compression='png', widthHeight=[w, h], frame=[f]) writes the current weights'
render to that file and returns the file name, as Maya's playblast does for an image.
"""

from __future__ import annotations

import cv2
import numpy as np

from facegraph.plugins.rigs.render import Renderer

from tests.fakes.maya_server import FakeCmds, FakeMayaServer


class RenderingCmds(FakeCmds):
    """FakeCmds for one rig's blendShape node, able to playblast it."""

    def __init__(self, rig):
        self.rig = rig
        self.aliases = [rig.maya.alias(n) for n in rig.names]
        super().__init__({rig.maya.node: self.aliases})
        self.cameras: list[str] = []
        self.playblasts: list[dict] = []
        self._renderers: dict[int, Renderer] = {}

    def lookThru(self, camera):  # noqa: N802 (Maya's name)
        self.cameras.append(str(camera))
        return None

    def playblast(self, completeFilename=None, format=None, compression=None, widthHeight=None,  # noqa: N803, A002
                  frame=None, **flags):
        if format != "image" or compression != "png" or not completeFilename or not widthHeight:
            raise RuntimeError("playblast: this fake supports format='image', compression='png', "
                               "completeFilename and widthHeight")
        width, height = (int(v) for v in widthHeight)
        node = self.rig.maya.node
        weights = np.array([self.attrs.get(f"{node}.{a}", 0.0) for a in self.aliases], np.float32)
        renderer = self._renderers.get(width) or self._renderers.setdefault(width, Renderer.for_rig(self.rig, width))
        image = renderer.render(weights)
        if height != width:
            image = cv2.resize(image, (width, height))
        if not cv2.imwrite(str(completeFilename), image):
            raise RuntimeError(f"playblast: cannot write {completeFilename}")
        with self.lock:
            self.playblasts.append({"file": str(completeFilename), "frame": frame, "flags": dict(flags)})
        return str(completeFilename)


def rendering_maya_server(rig, **options) -> FakeMayaServer:
    """A FakeMayaServer whose `cmds` is a RenderingCmds for `rig` (start it, or use it as a context manager)."""
    server = FakeMayaServer({rig.maya.node: [rig.maya.alias(n) for n in rig.names]}, **options)
    server.cmds = RenderingCmds(rig)
    return server
