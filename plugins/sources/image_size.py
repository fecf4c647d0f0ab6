"""An encoded image's declared size, read from its header before decoding (decompression bombs).

    check_declared_size(data, max_pixels, "frame")   # ValueError when the header says w*h > max_pixels

A 631-byte JPEG may declare 20000 x 20000 pixels and decode to 1.2 GB; the header says so, so
the limit is checked before any decoding work is done, for every format OpenCV decodes that
facegraph accepts (JPEG past any APPn segment, PNG, WebP lossy/lossless/extended, TIFF, BMP, GIF,
PNM); the other formats OpenCV decodes (JPEG 2000, EXR, HDR, AVIF, PFM, Sun raster) are refused.
"""

from __future__ import annotations

import struct

MAX_PIXELS = 64 * 1024 * 1024   # default limit: 8192 x 8192; a 4K frame is 8.3 Mpx
_SOF = {0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF}   # frame headers


def declared_size(data) -> tuple[int, int] | None:
    """(width, height) the header of a JPEG, PNG, WebP, TIFF, BMP, GIF or PNM declares; None for another
    format or a truncated header. `data` is the whole encoded image (bytes, bytearray or a buffer)."""
    view = memoryview(data).cast("B") if not isinstance(data, (bytes, bytearray)) else data
    head = bytes(view[:32])
    try:
        if head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR":
            return struct.unpack_from(">II", head, 16)
        if head[:2] == b"\xff\xd8":
            return _jpeg(view)
        if head[:4] == b"RIFF" and head[8:12] == b"WEBP":
            return _webp(bytes(view[:30]))
        if head[:4] in (b"II*\x00", b"MM\x00*"):
            return _tiff(view)
        if head[:2] == b"BM":
            width, height = struct.unpack_from("<ii", head, 18)
            return abs(width), abs(height)
        if head[:6] in (b"GIF87a", b"GIF89a"):
            return struct.unpack_from("<HH", head, 6)
        if head[:1] == b"P" and head[1:2] in b"123456":
            return _pnm(bytes(view[:1024]))
    except struct.error:   # a header cut short
        return None
    return None


def _jpeg(data) -> tuple[int, int] | None:
    i = 2
    while i + 9 <= len(data):       # walk the marker segments up to the frame header (past any APPn)
        if data[i] != 0xFF:
            return None
        marker = data[i + 1]
        if marker == 0xFF:          # fill byte
            i += 1
            continue
        if marker in _SOF:
            height, width = struct.unpack_from(">HH", data, i + 5)
            return width, height
        if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7:   # markers without a length
            i += 2
            continue
        i += 2 + struct.unpack_from(">H", data, i + 2)[0]
    return None


def _webp(head: bytes) -> tuple[int, int] | None:
    chunk = head[12:16]
    if chunk == b"VP8 ":            # lossy: 14-bit width and height after the start code
        width, height = struct.unpack_from("<HH", head, 26)
        return width & 0x3FFF, height & 0x3FFF
    if chunk == b"VP8L":            # lossless: 14-bit width-1 and height-1, packed
        bits = struct.unpack_from("<I", head, 21)[0]
        return (bits & 0x3FFF) + 1, ((bits >> 14) & 0x3FFF) + 1
    if chunk == b"VP8X":            # extended: 24-bit canvas width-1 and height-1
        return (int.from_bytes(head[24:27], "little") + 1, int.from_bytes(head[27:30], "little") + 1)
    return None


def _tiff(data) -> tuple[int, int] | None:
    order = "<" if bytes(data[:2]) == b"II" else ">"
    offset = struct.unpack_from(order + "I", data, 4)[0]
    count = struct.unpack_from(order + "H", data, offset)[0]
    found = {}
    for k in range(min(count, 512)):
        tag, kind, _, value = struct.unpack_from(order + "HHI4s", data, offset + 2 + 12 * k)
        if tag in (256, 257):       # ImageWidth, ImageLength: SHORT or LONG
            found[tag] = struct.unpack_from(order + ("H" if kind == 3 else "I"), value)[0]
    return (found[256], found[257]) if len(found) == 2 else None


def _pnm(head: bytes) -> tuple[int, int] | None:
    tokens = []
    for line in head[2:].split(b"\n"):
        tokens += line.split(b"#", 1)[0].split()
        if len(tokens) >= 2:
            return int(tokens[0]), int(tokens[1])
    return None


# formats OpenCV decodes whose size this module does not read: refused rather than decoded blind
_OTHER_FORMATS = ((b"\x00\x00\x00\x0cjP  ", "JPEG 2000"), (b"\xff\x4f\xff\x51", "JPEG 2000"),
                  (b"\x76\x2f\x31\x01", "OpenEXR"), (b"#?RADIANCE", "Radiance HDR"), (b"#?RGBE", "Radiance HDR"),
                  (b"\x59\xa6\x6a\x95", "Sun raster"), (b"PF\n", "PFM"), (b"Pf\n", "PFM"))


def _other_format(head: bytes) -> str | None:
    if head[4:12] in (b"ftypavif", b"ftypavis"):
        return "AVIF"
    return next((name for magic, name in _OTHER_FORMATS if head.startswith(magic)), None)


def check_declared_size(data: bytes, max_pixels: int = MAX_PIXELS, what: str = "image") -> None:
    """ValueError naming `what` when the header declares more than `max_pixels` pixels."""
    try:
        size = declared_size(data)
    except ValueError:   # a PNM header with non-numbers
        size = None
    if size is not None and size[0] * size[1] > max_pixels:
        raise ValueError(f"{what} declares {size[0]}x{size[1]} pixels, over the limit of {max_pixels:,}")
    if size is None:
        other = _other_format(bytes(memoryview(data).cast("B")[:16]) if not isinstance(data, (bytes, bytearray))
                              else bytes(data[:16]))
        if other:
            raise ValueError(f"{what}: {other} images are not read (their size cannot be checked before decoding); "
                             "use JPEG, PNG, WebP, TIFF, BMP or PNM")
