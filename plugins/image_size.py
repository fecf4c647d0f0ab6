"""An encoded image's declared size, read from its header before decoding (decompression bombs).

    check_declared_size(data, max_pixels, "frame")   # ValueError when JPEG/PNG says w*h > max_pixels

A 631-byte JPEG may declare 20000 x 20000 pixels and decode to 1.2 GB; the header says so
in its first bytes, so the limit is checked before any decoding work is done.
"""

from __future__ import annotations

import struct

MAX_PIXELS = 64 * 1024 * 1024   # default limit: 8192 x 8192; a 4K frame is 8.3 Mpx
_SOF = {0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF}   # frame headers


def declared_size(data: bytes) -> tuple[int, int] | None:
    """(width, height) a JPEG or PNG header declares, or None for another or a truncated format."""
    data = bytes(data[:1 << 16]) if not isinstance(data, bytes) else data
    if data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) >= 24 and data[12:16] == b"IHDR":
        return struct.unpack(">II", data[16:24])
    if data[:2] != b"\xff\xd8":
        return None
    i = 2
    while i + 9 <= len(data):       # walk the marker segments up to the frame header
        if data[i] != 0xFF:
            return None
        marker = data[i + 1]
        if marker == 0xFF:          # fill byte
            i += 1
            continue
        if marker in _SOF:
            height, width = struct.unpack(">HH", data[i + 5:i + 9])
            return width, height
        if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7:   # markers without a length
            i += 2
            continue
        i += 2 + struct.unpack(">H", data[i + 2:i + 4])[0]
    return None


def check_declared_size(data: bytes, max_pixels: int = MAX_PIXELS, what: str = "image") -> None:
    """ValueError naming `what` when the header declares more than `max_pixels` pixels."""
    size = declared_size(data)
    if size is not None and size[0] * size[1] > max_pixels:
        raise ValueError(f"{what} declares {size[0]}x{size[1]} pixels, over the limit of {max_pixels:,}")
