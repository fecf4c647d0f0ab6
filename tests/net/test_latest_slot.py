"""plugins/net/latest_slot.py: the newest value wins, a waiting sender wakes on a put, stop ends it."""

import threading

from facegraph.plugins.net.latest_slot import LatestSlot


def test_a_put_replaces_a_value_not_taken_and_says_so():
    slot = LatestSlot()
    assert slot.put(1) is False and slot.put(2) is True
    assert slot.take(0.0) == 2                    # the newest; the replaced one is gone
    assert slot.put(3) is False and slot.discard() is True and slot.discard() is False


def test_a_waiting_sender_wakes_on_a_put():
    slot, got = LatestSlot(), []
    sender = threading.Thread(target=lambda: got.append(slot.take(0.0)))
    sender.start()
    slot.put("frame")
    sender.join(10)                               # a generous safety timeout, not a measurement
    assert got == ["frame"]


def test_stop_ends_take_and_drain_hands_over_the_last_value():
    slot = LatestSlot()
    slot.put("last")
    slot.stop()
    assert slot.take(float("inf")) is None        # not draining: nothing more goes out
    slot = LatestSlot()
    slot.put("last")
    slot.stop()
    assert slot.take(float("inf"), drain=True) == "last" and slot.take(0.0, drain=True) is None


def test_a_sender_blocked_in_take_returns_none_on_stop():
    slot, got = LatestSlot(), []
    sender = threading.Thread(target=lambda: got.append(slot.take(0.0)))
    sender.start()
    slot.stop()
    sender.join(10)
    assert got == [None]
