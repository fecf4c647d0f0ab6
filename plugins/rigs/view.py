"""What a camera gives and a frontal render does not: head rotation, framing, lighting, background.

    view = View(yaw=15, pitch=-5, roll=3, zoom=0.9, shift=(0.05, 0), light_azimuth=30, background=(0.2, 0.3, 0.4))
    image = renderer.render(weights, view)
    views = sample_views(n, seed)        # training augmentation: one View per sample, frontal for some

Angles are degrees. The head turns about the middle of the neutral mesh's bounding box:
yaw about the vertical axis (positive: the face turns toward the image's right, the
subject's left), pitch about the horizontal axis (positive: the face tilts down), roll about
the view axis (positive: counter-clockwise in the image). The rotation is R = Rz(roll)
Ry(yaw) Rx(pitch), the order the regressors' poses are decomposed in. `zoom` scales the
framed face about the image centre, `shift` moves it by a fraction of the image size
(x right, y down). The light's azimuth turns it about the vertical axis (positive: from the
image's right), its elevation tilts it up; `light_intensity` scales the direct light,
`ambient` replaces the rig's ambient term, `background` (RGB in [0, 1]) its background.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import asdict, dataclass

import numpy as np

from facegraph.engine.errors import FacegraphError

# the ranges of sample_views: small head turns and the framing and light of a webcam
RANGES = {"yaw": 15.0, "pitch": 15.0, "roll": 10.0}
FRONTAL_FRACTION = 0.25   # training samples rendered frontal, as before augmentation


@dataclass(frozen=True)
class View:
    """Camera conditions of one render; the defaults are the rig's frontal render."""

    yaw: float = 0.0
    pitch: float = 0.0
    roll: float = 0.0
    zoom: float = 1.0
    shift: tuple[float, float] = (0.0, 0.0)
    light_azimuth: float | None = None     # degrees; None: the rig's light direction
    light_elevation: float | None = None
    light_intensity: float = 1.0
    ambient: float | None = None
    background: tuple[float, float, float] | None = None

    @property
    def rotates(self) -> bool:
        return bool(self.yaw or self.pitch or self.roll)

    def rotation(self) -> np.ndarray:
        """R = Rz(roll) Ry(yaw) Rx(pitch) in mesh axes (x right, y up, z toward the viewer)."""
        x, y, z = (math.radians(a) for a in (self.pitch, self.yaw, self.roll))
        rx = np.array([[1, 0, 0], [0, math.cos(x), -math.sin(x)], [0, math.sin(x), math.cos(x)]])
        ry = np.array([[math.cos(y), 0, math.sin(y)], [0, 1, 0], [-math.sin(y), 0, math.cos(y)]])
        rz = np.array([[math.cos(z), -math.sin(z), 0], [math.sin(z), math.cos(z), 0], [0, 0, 1]])
        return rz @ ry @ rx

    def rotate(self, vertices: np.ndarray, pivot: np.ndarray) -> np.ndarray:
        r = self.rotation().astype(np.float32)
        pivot = np.asarray(pivot, np.float32)
        return (vertices - pivot) @ r.T + pivot

    def reframe(self, points: np.ndarray, size: int) -> np.ndarray:
        """Projected points (pixels) zoomed about the image centre and shifted."""
        if self.zoom == 1.0 and self.shift == (0.0, 0.0):
            return points
        out = points.copy()
        half = size / 2
        out[:, 0] = (points[:, 0] - half) * self.zoom + half + self.shift[0] * size
        out[:, 1] = (points[:, 1] - half) * self.zoom + half + self.shift[1] * size
        out[:, 2] = points[:, 2] * self.zoom
        return out

    def light_direction(self, base: np.ndarray) -> np.ndarray:
        """A unit light direction from the azimuth/elevation given (the base's for the one missing)."""
        base_azimuth = math.degrees(math.atan2(base[0], base[2]))
        base_elevation = math.degrees(math.asin(max(-1.0, min(1.0, base[1] / np.linalg.norm(base)))))
        az = math.radians(base_azimuth if self.light_azimuth is None else self.light_azimuth)
        el = math.radians(base_elevation if self.light_elevation is None else self.light_elevation)
        return np.array([math.cos(el) * math.sin(az), math.sin(el), math.cos(el) * math.cos(az)], np.float32)

    def to_json(self) -> dict:
        return asdict(self)


FRONTAL = View()


def sample_views(count: int, seed: int, frontal_fraction: float = FRONTAL_FRACTION) -> list[View]:
    """One View per training sample, drawn from `seed`: deterministic per sample index.

    A `frontal_fraction` of samples keep the rig's frontal render; the rest draw a head turn
    (yaw and pitch within +-15 degrees, roll within +-10), zoom 0.85-1.1, a shift of up to 6 % of
    the image, a light from up to 50 degrees aside and 40 above or 20 below, its intensity 0.7-1.2,
    ambient 0.25-0.45 and a background of random grey level and tint.
    """
    rng = np.random.default_rng([seed, 0x5EED])
    views = []
    for _ in range(count):
        draws = rng.uniform(-1, 1, 12)
        if rng.random() < frontal_fraction:
            views.append(FRONTAL)
            continue
        grey = 0.2 + 0.6 * (draws[9] + 1) / 2
        tint = 0.08 * draws[10:12]
        views.append(View(
            yaw=round(RANGES["yaw"] * draws[0], 3), pitch=round(RANGES["pitch"] * draws[1], 3),
            roll=round(RANGES["roll"] * draws[2], 3), zoom=round(0.975 + 0.125 * draws[3], 4),
            shift=(round(0.06 * draws[4], 4), round(0.06 * draws[5], 4)),
            light_azimuth=round(50 * draws[6], 2), light_elevation=round(10 + 30 * draws[7], 2),
            light_intensity=round(0.95 + 0.25 * draws[8], 3), ambient=round(0.35 + 0.1 * rng.uniform(-1, 1), 3),
            background=(round(grey + tint[0], 3), round(grey, 3), round(grey + tint[1], 3))))
    return views


def view_arguments(parser: argparse.ArgumentParser) -> None:
    """Camera conditions of a render (plugins/rigs/view.py): head turn, framing, light, background."""
    group = parser.add_argument_group("camera conditions (default: the rig's frontal render)")
    for name, unit in (("yaw", "degrees, + turns the face toward the image's right"),
                       ("pitch", "degrees, + tilts the face down"), ("roll", "degrees, + counter-clockwise"),
                       ("zoom", "face size relative to the rig's framing"),
                       ("light-azimuth", "degrees, + lights from the image's right"),
                       ("light-elevation", "degrees, + lights from above"),
                       ("light-intensity", "direct light scale (1 = the rig's)"),
                       ("ambient", "ambient light in [0, 1]")):
        group.add_argument(f"--{name}", type=float, default=None, help=unit)
    group.add_argument("--shift", type=float, nargs=2, default=None, metavar=("X", "Y"),
                       help="move the face by a fraction of the image (x right, y down)")
    group.add_argument("--background", type=float, nargs=3, default=None, metavar=("R", "G", "B"),
                       help="background colour, each in [0, 1]")


def view_from_args(args: argparse.Namespace):
    """The View the arguments ask for, or None when none was given (frontal)."""
    given = {k: getattr(args, k) for k in ("yaw", "pitch", "roll", "zoom", "light_azimuth", "light_elevation",
                                          "light_intensity", "ambient", "shift", "background")
             if getattr(args, k, None) is not None}
    if not given:
        return None
    for key, low, high in (("yaw", -90, 90), ("pitch", -90, 90), ("roll", -180, 180), ("zoom", 0.1, 10),
                           ("light_intensity", 0, 10), ("ambient", 0, 1)):
        if key in given and not low <= given[key] <= high:
            raise FacegraphError(f"--{key.replace('_', '-')}: expected {low}..{high}, found {given[key]}")
    if "background" in given and not all(0 <= v <= 1 for v in given["background"]):
        raise FacegraphError(f"--background: expected three values in [0, 1], found {given['background']}")
    for key in ("shift", "background"):
        if key in given:
            given[key] = tuple(given[key])
    return View(**given)
