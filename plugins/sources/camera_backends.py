"""Which OpenCV capture backend opens a camera on this OS, and which cameras there are.

`plan(device, backend, platform)` is a pure decision (tests pass every platform value);
`list_devices()` names the V4L2 nodes on Linux; `probe(count)` tries indices elsewhere.
"""

from __future__ import annotations

import glob
import os
import sys
from dataclasses import dataclass

import cv2

# name -> (OpenCV API id, the platforms it exists on; empty = every platform)
BACKENDS = {
    "auto": (cv2.CAP_ANY, ()),
    "any": (cv2.CAP_ANY, ()),
    "v4l2": (cv2.CAP_V4L2, ("linux",)),
    "dshow": (cv2.CAP_DSHOW, ("win32", "cygwin")),
    "msmf": (cv2.CAP_MSMF, ("win32", "cygwin")),
    "avfoundation": (cv2.CAP_AVFOUNDATION, ("darwin",)),
}


def os_family(platform: str) -> str:
    """'linux', 'windows', 'macos' or 'other' for a sys.platform value."""
    if platform.startswith("linux"):
        return "linux"
    if platform in ("win32", "cygwin"):
        return "windows"
    if platform == "darwin":
        return "macos"
    return "other"


# The backend an integer device opens with, per OS. Windows: DirectShow, which the VTuber apps
# use and which takes a FOURCC such as MJPG; `backend: msmf` picks Media Foundation instead.
DEFAULT_FOR_OS = {"linux": "v4l2", "windows": "dshow", "macos": "avfoundation", "other": "any"}


@dataclass(frozen=True)
class Plan:
    """How to open a device: VideoCapture(target, api); `must_exist` is a path to check first."""

    target: int | str
    backend: str
    api: int
    must_exist: str | None

    @property
    def label(self) -> str:
        if isinstance(self.target, int):
            return f"/dev/video{self.target}" if self.must_exist else f"camera {self.target}"
        return self.target


class BackendError(ValueError):
    """A backend that does not exist on this OS."""


def plan(device: int | str, backend: str = "auto", platform: str | None = None) -> Plan:
    """The capture plan for `device` (index, device path, file or URL) with `backend` on `platform`.

    An index opens through the OS's camera backend (DEFAULT_FOR_OS) and, on Linux only, must
    exist as /dev/videoN. A string is a path or URL: with `auto` a /dev path on Linux uses V4L2,
    anything else lets OpenCV choose. A path (not a URL) must exist.
    """
    platform = platform or sys.platform
    family = os_family(platform)
    if backend not in BACKENDS:
        raise BackendError(f"unknown backend {backend!r} (expected one of {', '.join(BACKENDS)})")
    api, platforms = BACKENDS[backend]
    if platforms and platform not in platforms:
        default = DEFAULT_FOR_OS[family]
        raise BackendError(f"backend {backend!r} exists only on {'/'.join(platforms)}, not on {platform}; "
                           f"use auto (here: {default})")
    if isinstance(device, int):
        name = DEFAULT_FOR_OS[family] if backend == "auto" else backend
        check = f"/dev/video{device}" if family == "linux" else None
        return Plan(device, name, BACKENDS[name][0], check)
    is_url = "://" in device
    if backend == "auto":
        backend = "v4l2" if family == "linux" and device.startswith("/dev/") else "any"
    return Plan(device, backend, BACKENDS[backend][0], None if is_url else device)


def list_devices() -> list[str]:
    """'/dev/videoN (name)' for every V4L2 node on this machine (sysfs gives the names)."""
    found = []
    for path in sorted(glob.glob("/dev/video*"), key=lambda p: int(p[10:]) if p[10:].isdigit() else 1 << 30):
        try:
            with open(f"/sys/class/video4linux/{os.path.basename(path)}/name", encoding="utf-8") as f:
                found.append(f"{path} ({f.read().strip()})")
        except OSError:
            found.append(path)
    return found


def probe(count: int, platform: str | None = None, opener=cv2.VideoCapture) -> list[str]:
    """'N (WxH)' for each index 0..count-1 that opens and delivers a frame with the OS's backend.

    The only listing OpenCV offers on Windows and macOS (no device names); each missing index
    costs one failed open.
    """
    found = []
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_ERROR)  # a warning per missing index
    try:
        for index in range(count):
            p = plan(index, "auto", platform)
            cap = opener(index, p.api)
            try:
                ok, frame = cap.read() if cap.isOpened() else (False, None)
                if ok and frame is not None:
                    found.append(f"{index} ({frame.shape[1]}x{frame.shape[0]}, {p.backend})")
            finally:
                cap.release()
    finally:
        cv2.utils.logging.setLogLevel(level)
    return found


def devices_line(platform: str | None = None) -> str:
    """What an error about a missing camera ends with: the devices found, or how to list them."""
    if os_family(platform or sys.platform) == "linux":
        devices = list_devices()
        return "devices found: " + (", ".join(devices) if devices else "none (no /dev/video* on this machine)")
    return "list the cameras with `facegraph devices`"
