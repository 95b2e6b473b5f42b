"""What a node reports about its own health: its /diagnostics (:class:`Diagnostics`), its
rate-limited health log (:class:`EventLog`), where a slow cycle went (:class:`Sections`)
and the kernels compiled inside its loop (:func:`compiled_in_loop`)."""
from __future__ import annotations

import time

from cdsm_core.io import topics
from cdsm_core.runtime.input_checks import InputGuard
from cdsm_core.runtime.loop_stats import LoopStats

from .qos import qos_profiles


class Diagnostics:
    """Publishes this node's DiagnosticStatus, and its devices' (``devices``), on /diagnostics
    every ``period`` s.

    :meth:`maybe_publish` (the loops, between ticks) sends the node's status and, on its next
    call, the devices' in a second message: the hardware's whole report (its loop statistics
    and 15 device statuses) took 4-6 ms to build and send, over a 4 ms period, so one tick a
    second was late; each half fits in a period.  Readers take statuses by name from every
    message.  :meth:`publish` (a state change) sends both at once."""

    def __init__(self, node, stats: LoopStats, guards: list[InputGuard], period: float = 1.0):
        from diagnostic_msgs.msg import DiagnosticArray
        self.node = node
        self.stats = stats
        self.guards = guards
        self.period_ns = int(period * 1e9)
        self.next_ns = time.monotonic_ns() + self.period_ns
        self.pub = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos_profiles()['status'])
        self.extra = lambda: ({}, 0, '')  # () -> (values, level, message) from the node
        self.devices = lambda: []         # () -> per-device statuses (cdsm_core/runtime/device_status.py)
        self.parts = Sections()
        self._devices_due = False         # the second half of the report goes out on the next call

    def maybe_publish(self, now_ns: int | None = None) -> None:
        if self._devices_due:
            self._devices_due = False
            self.parts.start()
            self._send(self._device_statuses())
            return
        now_ns = time.monotonic_ns() if now_ns is None else now_ns
        if now_ns < self.next_ns:
            return
        self.next_ns = now_ns + self.period_ns
        self.parts.start()
        self._send([self._loop_status()])
        self._devices_due = True

    def publish(self) -> None:
        self.parts.start()
        self._send([self._loop_status()] + self._device_statuses())
        self._devices_due = False

    def _loop_status(self):
        from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
        parts = self.parts
        values = self.stats.values()
        parts.mark('statistics')
        rejected = 0
        for guard in self.guards:
            values[f'accepted.{guard.topic}'] = guard.accepted
            values[f'rejected.{guard.topic}'] = guard.rejected_total
            for reason, count in guard.rejected.items():
                values[f'rejected.{guard.topic}.{reason}'] = count
            rejected += guard.rejected_total
        values['rejected_total'] = rejected
        extra, level, message = self.extra()
        values.update(extra)
        parts.mark('node values')
        compiled = compiled_in_loop(self.node)
        if compiled:
            values['compiled_in_loop'] = ', '.join(compiled)
        if level == 0 and rejected:
            level, message = 1, f'{rejected} input messages rejected'
        status = DiagnosticStatus(level=bytes([level]), name=f'{self.node.get_fully_qualified_name()}: loop',
                                  message=message or 'ok', hardware_id=self.node.get_fully_qualified_name())
        status.values = [KeyValue(key=k, value=(f'{v:.4g}' if isinstance(v, float) else str(v)))
                         for k, v in values.items()]
        parts.mark('node status')
        return status

    def _device_statuses(self) -> list:
        from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
        devices = [DiagnosticStatus(level=bytes([d.level]), name=d.name, message=d.message, hardware_id=d.hardware_id,
                                    values=[KeyValue(key=k, value=str(v)) for k, v in d.values.items()])
                   for d in self.devices()]
        self.parts.mark('device statuses')
        return devices

    def _send(self, statuses: list) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        if not statuses:
            return
        parts = self.parts
        array = DiagnosticArray(status=statuses)
        array.header.stamp = self.node.get_clock().now().to_msg()
        parts.mark('message')
        self.pub.publish(array)
        parts.mark('publish')
        slow = parts.done(0.02)
        if slow:
            self.node.get_logger().warning(f'diagnostics took {parts.total() * 1e3:.0f} ms: {slow}')


class EventLog:
    """Health events of a node: counted by key, logged the moment the first one happens,
    then at most once per ``period`` with the count (a stall can repeat one 250 times a second)."""

    def __init__(self, logger, period: float = 1.0):
        self.logger = logger
        self.period_ns = int(period * 1e9)
        self.counts: dict[str, int] = {}
        self._last: dict[str, int] = {}

    def __call__(self, key: str, message: str, level: str = 'warning') -> None:
        count = self.counts[key] = self.counts.get(key, 0) + 1
        now = time.monotonic_ns()
        if count == 1 or now - self._last.get(key, 0) >= self.period_ns:
            self._last[key] = now
            text = f'{message} [{key}: {count} so far]'
            # one call site per severity: rclpy refuses a call site whose severity changes
            # ("Logger severity cannot be changed between calls") -- it killed a low level
            if level == 'error':
                self.logger.error(text)
            elif level == 'info':
                self.logger.info(text)
            else:
                self.logger.warning(text)


def compiled_in_loop(node) -> list[str]:
    """numba kernels that gained a signature since the node's warm-up (logged once each)."""
    grown = [name for name, (kernel, count) in getattr(node, '_kernels', {}).items()
             if len(kernel.signatures) > count]
    reported = node.__dict__.setdefault('_compiled_reported', set())
    for name in set(grown) - reported:
        reported.add(name)
        node.get_logger().error(f'numba kernel {name} compiled inside the loop (after the warm-up): '
                                'a tick of up to hundreds of ms')
    return grown


class Sections:
    """Where a slow cycle went: ``mark(name)`` after each part of a cycle (a perf_counter read,
    ~0.1 us); ``done(limit)`` returns ``'name 1.2 ms, name 310.4 ms, ...'`` when the cycle
    took longer than ``limit`` seconds, else ''.  A stall inside rclpy or the middleware
    then names the call it happened in."""

    def __init__(self):
        self.t = [time.perf_counter()]
        self.names: list[str] = []

    def start(self) -> None:
        self.t[:] = [time.perf_counter()]
        self.names.clear()

    def mark(self, name: str) -> None:
        self.t.append(time.perf_counter())
        self.names.append(name)

    def total(self) -> float:
        return self.t[-1] - self.t[0]

    def done(self, limit: float) -> str:
        if self.total() <= limit:
            return ''
        return ', '.join(f'{name} {(b - a) * 1e3:.1f} ms' for name, a, b in zip(self.names, self.t, self.t[1:]))


def end_of_iteration(node, parts: Sections, timeout: float) -> None:
    """The end of a controller's loop iteration: its /diagnostics if due
    (Diagnostics.maybe_publish), then a ``slow_loop`` health event naming where the time
    went if the iteration took 20 ms longer than its wait of ``timeout`` s.  ``node`` has
    the ``diag`` (Diagnostics) and ``events`` (EventLog) the controllers build."""
    node.diag.maybe_publish()
    parts.mark('diagnostics')
    slow = parts.done(timeout + 0.02)      # a callback, or the wait overran by 20 ms
    if slow:
        node.events('slow_loop', f'loop iteration took {parts.total() * 1e3:.0f} ms '
                    f'(waited for at most {timeout * 1e3:.0f} ms): {slow}')
