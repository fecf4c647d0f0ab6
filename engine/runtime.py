"""The threaded runtime: one thread per node, bounded edges, draining, signals, error isolation."""

from __future__ import annotations

import logging
import signal
import threading
import time
from typing import TYPE_CHECKING
from dataclasses import dataclass

from facegraph.engine.edges import LATEST, Edge, Inbox, edge_queue
from facegraph.engine.errors import FacegraphError, FatalNodeError, NodeError
from facegraph.engine.node import Node, NodeContext, Source, is_sink
from facegraph.engine.packet import Packet
from facegraph.engine.run_progress import RunProgress
from facegraph.engine.stats import GraphStats, LatencyRecorder, NodeStats
from facegraph.engine.timers import Timers

if TYPE_CHECKING:   # for the annotation only: graph.py imports this module
    from facegraph.engine.graph import Graph

log = logging.getLogger("facegraph")

EXIT_OK, EXIT_FATAL, EXIT_SIGINT, EXIT_SIGTERM = 0, 1, 130, 143
EXIT_LOST = 3   # an offline graph finished, but a sink counted errors: packets it did not deliver (2 is argparse's)
ERROR_LOG_INTERVAL = 5.0  # seconds between repeated error lines of one node


@dataclass
class RunResult:
    exit_code: int
    stats: GraphStats
    message: str | None = None


class StartError(FacegraphError):
    """A node could not open; the graph did not start."""


class _ErrorLog:
    """Logs a node's first error at once, then at most one summary line per interval."""

    def __init__(self, node_id: str, type_name: str):
        self.label = f"node '{node_id}' ({type_name})"
        self.last = 0.0
        self.suppressed = 0

    def report(self, exc: BaseException, seq: int | None) -> None:
        now = time.monotonic()
        if now - self.last >= ERROR_LOG_INTERVAL:
            more = f" (+{self.suppressed} more errors)" if self.suppressed else ""
            at = f" at seq {seq}" if seq is not None else ""
            log.error("%s: error%s: %s: %s%s", self.label, at, type(exc).__name__, exc, more)
            self.last, self.suppressed = now, 0
        else:
            self.suppressed += 1


class _NodeRunner:
    """Runs one node: pulls joined input sets (or produces), processes, emits."""

    def __init__(self, runtime: "Runtime", node: Node, on_error: str):
        self.runtime = runtime
        self.node = node
        self.on_error = on_error
        self.inbox = Inbox()
        self.outputs: dict[str, list[Edge]] = {port: [] for port in type(node).outputs}
        self.stats = NodeStats(node.id, type(node).type_name)
        if is_sink(node):
            self.stats.end_to_end = LatencyRecorder()
        self.errors = _ErrorLog(node.id, type(node).type_name)
        self._error_count_lock = threading.Lock()  # count_error may come from a node's helper thread
        self.thread = threading.Thread(target=self._main, name=f"fg-{node.id}", daemon=True)
        self.pending: dict[str, list[Packet]] = {port: [] for port in self.outputs}
        node._emit = self.emit
        self.timers = Timers(label=self.errors.label)
        self.timers.owner = self.thread
        if isinstance(node, Source):
            self.timers.refuse = "a source has no timers: pace produce() with ctx.pacer(fps) or ctx.sleep_until(t)"
        self.single_output = next(iter(self.outputs)) if len(self.outputs) == 1 else None
        self.head: _NodeRunner | None = None            # chained: the runner whose thread runs this node
        self.chained: dict[str, list[_NodeRunner]] = {}  # output port -> the chained runners it feeds
        self.failed = False

    def members(self) -> list["_NodeRunner"]:
        """This runner and every runner chained after it, upstream first."""
        out = [self]
        for runners in self.chained.values():
            for runner in runners:
                out += runner.members()
        return out

    def chain_onto(self, head: "_NodeRunner") -> None:
        """Run on `head`'s thread from now on: its emits, timers and error checks see that thread."""
        self.head = head
        self.thread = head.thread
        self.timers.owner = head.thread

    def emit(self, port: str, packet: Packet) -> None:
        """Queue a packet for `port`; sent by the next flush (end of the current batch or timer).

        Only the node's own thread may emit (before it starts, open() may too): a packet from
        another thread would race the runner's flushes, so it stops the graph with one line.
        """
        current = threading.current_thread()
        if current is self.thread or self.thread.ident is None:
            self.pending[port].append(packet)
            return
        message = (f"{self.errors.label}: emit() from thread '{current.name}'; a node emits only from its own "
                   "thread (process() or a ctx.after/ctx.every timer): see 'Helper threads' in docs/plugins.md")
        self.runtime.fatal(message)
        raise RuntimeError(message)

    def flush(self) -> None:
        """Send the pending packets; each list is cleared in place (the run loop holds a reference).
        Chained runners get them at once, on this thread."""
        for port, packets in self.pending.items():
            if packets:
                for edge in self.outputs[port]:
                    edge.put_many(packets)
                self.stats.packets_out += len(packets)
                for runner in self.chained.get(port, ()):
                    runner.deliver(packets)
                packets.clear()

    def deliver(self, packets: list[Packet]) -> None:
        """Chained: process `packets` (from the node before) here and now, as this node's own loop would."""
        if self.failed:
            self.inbox.joined[0].dropped += len(packets)
            return
        port = self.inbox.joined[0].port
        self.stats.packets_in += len(packets)
        try:
            self._process_sets([{port: packet} for packet in packets])
            self.flush()
        except (FatalNodeError, NodeError) as exc:
            self.failed = True
            self._fail(f"node '{self.node.id}' ({self.stats.type_name}): {exc}")

    def _fire_timers(self) -> None:
        """Run the due timers on this thread: an error in one is counted like one from process()."""
        try:
            self.timers.run_due()
        except (FatalNodeError, NodeError):
            raise
        except Exception as exc:
            self.count_error(exc)
        self.flush()

    def _fire_member_timers(self, members: list["_NodeRunner"]) -> None:
        """The due timers of this runner and of those chained after it (a chained node's fail alone)."""
        for runner in members:
            if not runner.timers:
                continue
            if runner is self:
                self._fire_timers()
            elif not runner.failed:
                try:
                    runner._fire_timers()
                except (FatalNodeError, NodeError) as exc:
                    runner.failed = True
                    runner._fail(f"node '{runner.node.id}' ({runner.stats.type_name}): {exc}")

    @staticmethod
    def _next_due(members: list["_NodeRunner"]) -> float | None:
        dues = [due for due in (r.timers.next_due() for r in members if r.timers) if due is not None]
        return min(dues) if dues else None

    def _drain_timers(self) -> None:
        """The inputs ended: keep firing the pending `after` timers (this node's, then the chained ones')
        until none is left or the graph stops."""
        stop = self.runtime.stop_event
        members = self.members()
        for runner in members:
            runner.timers.drop_periodic()
        while not stop.is_set():
            due = self._next_due(members)
            if due is None or stop.wait(max(0.0, due - time.monotonic())):
                return
            self._fire_member_timers(members)

    def _main(self) -> None:
        try:
            if isinstance(self.node, Source):
                self._run_source()
            else:
                self._run_node()
        except (FatalNodeError, NodeError) as exc:
            self._fail(f"node '{self.node.id}' ({self.stats.type_name}): {exc}")
        except Exception as exc:  # a bug in a node's loop: stop the graph, say where
            log.debug("node %s crashed", self.node.id, exc_info=True)
            self._fail(f"node '{self.node.id}' ({self.stats.type_name}) crashed: {type(exc).__name__}: {exc}")
        finally:
            for runner in self.members():   # upstream first: a chained node ends after the one feeding it
                runner._end()

    def _end(self) -> None:
        """Close the node and tell everything downstream that no more packets come."""
        try:
            self.node.close()
        except (FatalNodeError, NodeError) as exc:   # e.g. a take's last rows did not reach the disk
            self.runtime.fatal(f"node '{self.node.id}' ({self.stats.type_name}): {exc}")
        except Exception as exc:
            log.error("node '%s': close failed: %s: %s", self.node.id, type(exc).__name__, exc)
        for edges in self.outputs.values():
            for edge in edges:
                edge.finish()

    def _fail(self, message: str) -> None:
        """Stop the graph for a fatal error here: what this node already made still drains
        downstream; its own inbox closes so upstream never blocks on it."""
        self.inbox.close()
        try:
            self.flush()
        finally:
            self.runtime.fatal(message)

    def collect_drops(self) -> None:
        """Copy drop counters into stats (after the run: producers may drop into a closed inbox)."""
        self.stats.unjoined = self.inbox.unjoined
        self.stats.input_drops = {e.port: e.dropped for e in self.inbox.edges}

    def _run_source(self) -> None:
        stopping = self.runtime.stop_event.is_set
        # `latest` edges never block, so a source that outruns its consumers (fps 0) would keep
        # the GIL for whole switch intervals (5 ms) and starve them: 28 of 20,000 packets reached
        # a sink. When an emit made such an edge drop, the source yields the GIL at once instead;
        # a paced source never drops and pays nothing. `block` edges wait, which yields anyway.
        edges = [e for port_edges in self.outputs.values() for e in port_edges if e.policy == LATEST]
        dropped = 0
        produced = self.node.produce()
        try:
            for item in produced:
                if isinstance(item, Packet):
                    self.emit(self.single_output, item)
                else:
                    for port, packet in item.items():
                        self.emit(port, packet)
                self.flush()
                if stopping():
                    break
                if edges:
                    now_dropped = sum(e.dropped for e in edges)
                    if now_dropped != dropped:
                        dropped = now_dropped
                        time.sleep(0)
        finally:
            close = getattr(produced, "close", None)
            if close is not None:
                close()

    def _run_node(self) -> None:
        stats, inbox = self.stats, self.inbox
        clock = time.monotonic
        members = self.members()   # this node and the ones chained after it: their timers run here
        while True:
            due = self._next_due(members)
            batch = inbox.next_sets(timeout=None if due is None else max(0.0, due - clock()))
            if batch is None:
                self._drain_timers()
                return
            self._fire_member_timers(members)
            stats.packets_in += len(batch)
            self._process_sets(batch)
            self.flush()

    def _process_sets(self, batch: list[dict[str, Packet]]) -> None:
        """process() each joined set in order, timing it; results go to `pending` (sent by flush)."""
        # The per-packet path is kept flat (locals, no helper calls): it bounds throughput.
        stats, process = self.stats, self.node.process
        clock = time.monotonic
        record = stats.processing.add
        record_e2e = stats.end_to_end.add if stats.end_to_end is not None else None
        single = self.single_output
        out = self.pending[single] if single is not None else None   # flush() clears it in place
        for packets in batch:
            start = clock()
            try:
                result = process(packets)
            except (FatalNodeError, NodeError):
                raise
            except Exception as exc:
                self._count_error(exc, packets)
                continue
            end = clock()
            record(end - start)
            if record_e2e is not None:
                # only capture times: a media or animation clock would give nonsense (-2851 ms)
                captured = [p.t for p in packets.values() if p.captured]
                if captured:
                    record_e2e(end - min(captured))
            if result is None:
                continue
            first = next(iter(packets.values()))
            if out is not None:
                out.append(first.derive(result))
            elif isinstance(result, dict):
                for port, value in result.items():
                    self.pending[port].append(first.derive(value))
            else:
                raise FatalNodeError(f"process() returned {type(result).__name__}; a node with "
                                     f"{len(self.outputs)} outputs must return {{port: value}}")

    def count_error(self, exc: BaseException, seq: int | None = None) -> None:
        """An error the node handled itself (ctx.count_error): counted and logged like one from process()."""
        with self._error_count_lock:
            self.stats.errors += 1
        if self.on_error == "stop":
            message = f"error{f' at seq {seq}' if seq is not None else ''}: {type(exc).__name__}: {exc} (on_error: stop)"
            if self.thread.is_alive() and threading.current_thread() is not self.thread:
                # a node's own listener or timer thread: raising there would only kill that thread
                self.runtime.fatal(f"node '{self.node.id}' ({self.stats.type_name}): {message}")
                return
            raise FatalNodeError(message) from exc
        self.errors.report(exc, seq)

    def _count_error(self, exc: Exception, packets: dict[str, Packet]) -> None:
        self.count_error(exc, next(iter(packets.values())).seq)


class Runtime:
    """Owns the runners of one graph run."""

    def __init__(self, graph: Graph, drain_timeout: float = 1.5):
        self.graph = graph
        self.drain_timeout = drain_timeout
        self.stop_event = threading.Event()
        self.fatal_message: str | None = None
        self.exit_code = EXIT_OK
        self.stop_time: float | None = None
        nodes = {n.id: n for n in graph.spec.nodes}
        self.runners = {nid: _NodeRunner(self, graph.nodes[nid], nodes[nid].on_error) for nid in graph.order}
        for nid in graph.order:
            node_cls = type(graph.nodes[nid])
            joined = sum(not node_cls.inputs[port].side for port in nodes[nid].inputs)
            for port, wire in nodes[nid].inputs.items():
                declared = node_cls.inputs[port]
                upstream = graph.port_types.get((wire.node, wire.output))
                policy, capacity = edge_queue(graph.mode, wire.policy, wire.capacity, declared.policy,
                                              declared.capacity, upstream.block_capacity if upstream else None,
                                              joins=joined > 1 and not declared.side)
                edge = self.runners[nid].inbox.add_edge(port, policy, capacity, side=declared.side)
                self.runners[wire.node].outputs[wire.output].append(edge)
        if graph.spec.chain:
            self._chain()

    def _chain(self) -> None:
        """Operator chaining (as Flink does): a chainable node with one input, fed by a node that is not
        a source, runs on that node's thread; the hop (a queue, a wake-up, a thread switch) goes away.
        Stats, errors and drops stay per node; `chain: false` in the graph keeps a thread per node."""
        feeder = {id(edge): (runner, port) for runner in self.runners.values()
                  for port, edges in runner.outputs.items() for edge in edges}
        for nid in self.graph.order:   # upstream first, so a chain grows node by node
            runner = self.runners[nid]
            inbox = runner.inbox
            if not getattr(runner.node, "chainable", False) or len(inbox.edges) != 1 or inbox.sides:
                continue
            edge = inbox.edges[0]
            upstream, port = feeder[id(edge)]
            head = upstream.head or upstream
            if isinstance(head.node, Source):   # a source's loop paces frames and runs no timers
                continue
            upstream.outputs[port].remove(edge)
            upstream.chained.setdefault(port, []).append(runner)
            runner.chain_onto(head)

    # --- control ----------------------------------------------------------------------
    def request_stop(self, exit_code: int | None = None) -> None:
        """Stop sources; in-flight packets drain until `drain_timeout`, then queues are cut."""
        if exit_code is not None and self.exit_code == EXIT_OK:
            self.exit_code = exit_code
        if not self.stop_event.is_set():
            self.stop_time = time.monotonic()
            self.stop_event.set()

    def fatal(self, message: str) -> None:
        """Record the first fatal error (exit 1) and stop; the drain deadline still applies."""
        if self.fatal_message is None:
            self.fatal_message = message
            self.exit_code = EXIT_FATAL
        self.request_stop()

    def _abort(self) -> None:
        for runner in self.runners.values():
            runner.inbox.close()

    def _sleep(self, seconds: float) -> bool:
        """Sleep unless stopping; True when the full time passed."""
        return not self.stop_event.wait(seconds)

    # --- running ----------------------------------------------------------------------
    def _open_all(self) -> None:
        opened: list[Node] = []
        for nid in self.graph.order:
            node = self.graph.nodes[nid]
            ctx = NodeContext(nid, self.graph.mode, self.stop_event.is_set, self._sleep, self.graph.spec.file,
                              count_error=self.runners[nid].count_error,
                              connected=frozenset(self.graph.spec.node(nid).inputs),
                              running_mode=self.graph.running_modes.get(nid, "video"),
                              timers=self.runners[nid].timers, request_stop=self.request_stop)
            try:
                node.ctx = ctx
                node.open(ctx)
            except Exception as exc:
                for done in reversed(opened):
                    try:
                        done.close()
                    except Exception:
                        log.debug("close after failed open", exc_info=True)
                where = f"{self.graph.spec.file}: " if self.graph.spec.file else ""
                label = f"node '{nid}' ({type(node).type_name})"
                if isinstance(exc, FacegraphError):
                    raise StartError(f"{where}{label}: {exc}") from None
                log.debug("open failed", exc_info=True)
                raise StartError(f"{where}{label}: failed to open: {type(exc).__name__}: {exc}") from None
            opened.append(node)

    def run(self, handle_signals: bool = False, progress: bool = False) -> RunResult:
        self._open_all()
        previous = self._install_signals() if handle_signals else {}
        started = time.monotonic()
        shown = RunProgress(self.runners.values()) if progress else None
        if shown is not None:
            log.addFilter(shown.filter)
        try:
            for runner in self.runners.values():
                if runner.head is None:   # a chained runner runs on its head's thread
                    runner.thread.start()
            self._wait(shown.tick if shown is not None else None)
        finally:
            for signum, handler in previous.items():
                signal.signal(signum, handler)
            if shown is not None:
                log.removeFilter(shown.filter)
                shown.finish(self.exit_code)
        for runner in self.runners.values():
            runner.collect_drops()
        stats = GraphStats({nid: r.stats for nid, r in self.runners.items()}, time.monotonic() - started)
        if self.exit_code == EXIT_OK and self.graph.mode == "offline":   # live: drops and failed sends are by design
            lost = [f"sink '{nid}' counted {r.stats.errors} error{'s' if r.stats.errors > 1 else ''}"
                    for nid, r in self.runners.items() if is_sink(r.node) and r.stats.errors]
            if lost:   # a take missing rows must not look like a clean run to a script
                return RunResult(EXIT_LOST, stats, f"finished, but {', '.join(lost)} (packets it could not "
                                                   f"deliver, or bad peer messages; see the log or --stats)")
        return RunResult(self.exit_code, stats, self.fatal_message)

    def _wait(self, tick=None) -> None:
        threads = [r.thread for r in self.runners.values() if r.head is None]
        aborted = False
        while any(t.is_alive() for t in threads):
            for t in threads:
                t.join(0.05)
            if tick is not None:
                tick()
            if self.stop_time is None:
                continue
            waited = time.monotonic() - self.stop_time
            if not aborted and waited > self.drain_timeout:
                log.warning("graph did not drain within %.1f s of stopping; cutting queues", self.drain_timeout)
                self._abort()
                aborted = True
            if waited > self.drain_timeout + 0.4:
                stuck = ", ".join(r.node.id for r in self.runners.values() if r.head is None and r.thread.is_alive())
                log.warning("leaving nodes still busy at exit: %s", stuck)
                return

    def _install_signals(self) -> dict:
        previous = {}

        def handler(signum, _frame):
            self.request_stop(EXIT_SIGINT if signum == signal.SIGINT else EXIT_SIGTERM)

        for signum in (signal.SIGINT, signal.SIGTERM):
            previous[signum] = signal.signal(signum, handler)
        return previous
