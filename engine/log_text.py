"""Log lines carry text from the network (a request path, a Host header, an OSC address): never raw.

A terminal interprets escape sequences, so a peer could rewrite what the user reads (or worse, on
old terminals) by putting them in a path it makes facegraph log. The filter on facegraph's loggers
turns every control character of the formatted message into a visible escape: `\\x1b[2J` prints as
the six characters `\\x1b[2J`, not as a cleared screen.
"""

from __future__ import annotations

import logging
import re

_CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f-\x9f]")   # all but tab and newline


def printable(text: str) -> str:
    """`text` with control characters (other than tab and newline) as \\xNN escapes."""
    return _CONTROL.sub(lambda m: f"\\x{ord(m.group()):02x}", text)


class PrintableRecords(logging.Filter):
    """Formats each record's message once and escapes it (the arguments are where peer text arrives)."""

    def filter(self, record: logging.LogRecord) -> bool:
        try:
            message = record.getMessage()
        except Exception:   # a malformed format: the handler reports it as logging always does
            return True
        escaped = printable(message)
        if escaped != message or record.args:
            record.msg, record.args = escaped, None
        return True


def install() -> None:
    """Escape the records of facegraph's loggers (idempotent)."""
    for name in ("facegraph", "facegraph.preview.websockets", "facegraph.zap"):
        logger = logging.getLogger(name)
        if not any(isinstance(f, PrintableRecords) for f in logger.filters):
            logger.addFilter(PrintableRecords())
