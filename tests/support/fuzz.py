"""Shared settings for the property-based tests: fast, deterministic, and a guard against hangs."""

from __future__ import annotations

import contextlib
import signal

from hypothesis import HealthCheck, settings, strategies as st

# derandomize: the same examples on every run and machine (CI never sees a new flaky input)
FUZZ = settings(max_examples=150, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                       HealthCheck.function_scoped_fixture])


class Hang(AssertionError):
    """An example ran past the guard: a hang, not a slow machine (the guard is 100x the usual time)."""


@contextlib.contextmanager
def no_hang(seconds: float = 10.0):
    """Fail the example with Hang when it runs longer than `seconds` (SIGALRM; main thread only)."""
    def expired(_signum, _frame):
        raise Hang(f"no answer within {seconds} s")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


@contextlib.contextmanager
def bounded_memory(limit_bytes: int):
    """Fail when the block's peak Python allocation (tracemalloc) exceeds `limit_bytes`."""
    import tracemalloc

    tracemalloc.start()
    try:
        yield
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < limit_bytes, f"peak allocation {peak:,} bytes, over {limit_bytes:,}"


edits = st.lists(st.tuples(st.sampled_from(["delete", "insert", "duplicate", "replace"]), st.floats(0, 1),
                           st.integers(1, 40), st.text(alphabet=":-[]{}#&*!|>'\"\n\t ,.0123456789abcxyz", max_size=12)),
                 min_size=1, max_size=4)


def mutate(text: str, steps) -> str:
    for kind, where, length, insert in steps:
        at = int(where * len(text))
        if kind == "delete":
            text = text[:at] + text[at + length:]
        elif kind == "insert":
            text = text[:at] + insert + text[at:]
        elif kind == "duplicate":
            text = text[:at] + text[at:at + length] + text[at:]
        else:
            text = text[:at] + insert + text[at + length:]
    return text
