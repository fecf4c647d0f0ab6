"""Timers owned by the runtime (ctx.after / ctx.every on the node's thread); an emit from another thread is an error."""

import threading

import pytest

from facegraph.engine import Input, Node, Output
from facegraph.engine.testing import Pause, run_node
from facegraph.engine.timers import Pacer, Timers


class FakeClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def test_after_fires_once_at_its_time_and_a_cancelled_timer_never_fires():
    clock, fired = FakeClock(), []
    timers = Timers(clock)
    timers.after(1.0, lambda: fired.append("a"))
    cancelled = timers.after(0.5, lambda: fired.append("cancelled"))
    cancelled.cancel()
    timers.run_due(0.99)
    assert fired == []
    assert timers.next_due() == 1.0                 # the cancelled one is not the next any more
    timers.run_due(5.0)
    timers.run_due(10.0)
    assert fired == ["a"]
    assert timers.next_due() is None


def test_every_ticks_on_a_fixed_grid_and_skips_missed_ticks():
    clock, ticks = FakeClock(), []
    timers = Timers(clock)
    timer = timers.every(0.125, lambda: ticks.append(clock.now))
    for now in (0.125, 0.25, 0.375):
        clock.now = now
        timers.run_due()
    clock.now = 0.9                                  # busy for a while: one tick, not four bunched ones
    timers.run_due()
    assert ticks == [0.125, 0.25, 0.375, 0.9]
    assert timers.next_due() == 1.0                  # back on the grid
    timer.cancel()
    clock.now = 2.0
    timers.run_due()
    assert len(ticks) == 4


def test_drop_periodic_keeps_the_after_timers():
    timers, fired = Timers(FakeClock()), []
    timers.every(0.1, lambda: fired.append("every"))
    timers.after(0.2, lambda: fired.append("after"))
    timers.drop_periodic()
    timers.run_due(1.0)
    assert fired == ["after"]


@pytest.mark.parametrize("call, value", [("after", -1.0), ("every", 0.0), ("every", float("nan"))])
def test_a_bad_delay_is_one_clear_error(call, value):
    with pytest.raises(ValueError, match=f"node 'x' \\(t.y\\): ctx.{call} .*expected a finite number of seconds"):
        getattr(Timers(label="node 'x' (t.y)"), call)(value, lambda: None)


def test_pacer_waits_for_each_frame_from_its_first_call():
    clock, slept = FakeClock(), []
    pace = Pacer(lambda s: slept.append(round(s, 6)) or True, 10.0, clock)
    assert pace.wait(0) and slept == []
    clock.now = 0.03
    assert pace.wait(1) and slept == [0.07]
    clock.now = 0.5                                  # late: frame 2 is due now, no sleep
    assert pace.wait(2) and slept == [0.07]
    assert Pacer(lambda s: False, 0.0).wait(99)      # fps 0 never waits


class Echo(Node):
    """Passes its input on; on the first packet sets an after() timer that emits 'late'."""

    type_name = "testing.echo_after"
    inputs = {"in": Input()}
    outputs = {"out": Output()}

    def open(self, ctx):
        self.armed = False

    def process(self, packets):
        packet = packets["in"]
        if not self.armed:
            self.armed = True
            me = threading.current_thread()
            self.ctx.after(0.05, lambda: self.emit("out", ("late", threading.current_thread() is me), 99, packet.t))
        return packet.value


def test_an_after_timer_fires_on_the_node_thread_also_after_the_input_ended():
    run = run_node(Echo, items=["a", "b"])
    assert run.exit_code == 0
    assert run.values == ["a", "b", ("late", True)]   # the input ended first; the node waited for its timer
    assert run.stats.nodes["node"].packets_out == 3


class Ticker(Node):
    """Counts every() ticks; the ticks stop when the input ends."""

    type_name = "testing.ticker"
    inputs = {"in": Input()}
    outputs = {"out": Output()}

    def open(self, ctx):
        self.ticks = 0
        ctx.every(0.01, self.tick)

    def tick(self):
        self.ticks += 1

    def process(self, packets):
        return self.ticks


def test_every_runs_between_packets_and_stops_when_the_input_ends():
    run = run_node(Ticker, items=[0, Pause(0.3), 1])
    assert run.exit_code == 0                        # ended: the periodic timer did not keep it open
    first, second = run.values
    assert first < second                            # ticked while no packet came


class Failing(Node):
    type_name = "testing.failing_timer"
    inputs = {"in": Input()}
    outputs = {"out": Output()}

    def process(self, packets):
        self.ctx.after(0.0, self.boom)
        return packets["in"].value

    def boom(self):
        raise ValueError("timer went wrong")


def test_an_error_in_a_timer_is_counted_like_one_from_process():
    run = run_node(Failing, items=[1, 2])
    assert run.exit_code == 0 and run.values == [1, 2]
    assert run.stats.nodes["node"].errors == 2
    stopped = run_node(Failing, items=[1, 2], on_error="stop")
    assert stopped.exit_code == 1 and "timer went wrong" in stopped.message


class HelperEmitter(Node):
    """Emits from a thread of its own: not allowed."""

    type_name = "testing.helper_emitter"
    inputs = {"in": Input()}
    outputs = {"out": Output()}

    def process(self, packets):
        packet = packets["in"]
        helper = threading.Thread(target=self._emit_quietly, args=(packet,), name="my-helper")
        helper.start()
        helper.join()
        return packet.value

    def _emit_quietly(self, packet):
        try:
            self.emit("out", "x", 100, packet.t)
        except RuntimeError as exc:
            self.error = exc


def test_an_emit_from_a_foreign_thread_stops_the_graph_with_one_line():
    run = run_node(HelperEmitter, items=["a", "b"])
    assert run.exit_code == 1
    assert run.message.startswith("node 'node' (testing.helper_emitter): emit() from thread 'my-helper'; "
                                  "a node emits only from its own thread")
    assert "x" not in run.values


def test_a_timer_set_from_a_foreign_thread_is_refused():
    timers = Timers(label="node 'n' (t.t)")
    timers.owner = threading.current_thread()
    errors = []

    def other():
        try:
            timers.after(1.0, lambda: None)
        except RuntimeError as exc:
            errors.append(str(exc))

    thread = threading.Thread(target=other, name="other")
    thread.start()
    thread.join()
    assert errors == ["node 'n' (t.t): a timer set from thread 'other'; timers belong to the node's own thread "
                      "(open, process or a timer)"]
