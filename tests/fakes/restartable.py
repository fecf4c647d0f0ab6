"""What the fake servers share: start() and stop() on one port, restart() after a pause, `with` for both."""

from __future__ import annotations

import time


class Restartable:
    """A fake server that a subclass starts (returning itself, on the same port each time) and stops."""

    def start(self):
        raise NotImplementedError

    def stop(self) -> None:
        raise NotImplementedError

    def restart(self, down_for: float = 0.0) -> None:
        """The app quitting and starting again on the same port, `down_for` seconds later."""
        self.stop()
        if down_for:
            time.sleep(down_for)
        self.start()

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()
