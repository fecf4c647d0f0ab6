"""LatencyRecorder.recent: the newest samples in order, across the ring's wrap (benchmarks/soak.py windows)."""

import numpy as np

from facegraph.engine.stats import LatencyRecorder


def test_recent_gives_the_newest_samples_oldest_first_across_the_wrap():
    ring = LatencyRecorder(capacity=4)
    assert ring.recent(3).size == 0
    for value in range(3):
        ring.add(float(value))
    np.testing.assert_array_equal(ring.recent(2), [1.0, 2.0])
    for value in range(3, 7):
        ring.add(float(value))
    np.testing.assert_array_equal(ring.recent(3), [4.0, 5.0, 6.0])
    np.testing.assert_array_equal(ring.recent(99), [3.0, 4.0, 5.0, 6.0])   # at most what the ring keeps
