"""After a failed write, cut a line-based file back to its last complete line.

A full disk or a file-size limit stops a write part-way: the kernel takes what fits and the file
ends mid-row, which a CSV or JSON-lines reader then trips over. The sinks call this once on the
failure, so a take is complete up to its last full row.
"""

from __future__ import annotations

import os
import stat

_TAIL = 1 << 20   # a row is far shorter; looking further back is not worth reading


def cut_to_last_line(path: str) -> None:
    """Truncate the regular file at `path` just after its last newline (nothing for a device or pipe)."""
    try:
        fd = os.open(path, os.O_RDWR)
    except OSError:
        return
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode) or info.st_size == 0:
            return
        start = max(0, info.st_size - _TAIL)
        tail = os.pread(fd, info.st_size - start, start)
        end = tail.rfind(b"\n")
        keep = start + end + 1 if end >= 0 else (0 if start == 0 else info.st_size)
        if keep < info.st_size:
            os.ftruncate(fd, keep)
    except OSError:
        pass   # cannot read or truncate it: the message still says the take stopped
    finally:
        os.close(fd)
