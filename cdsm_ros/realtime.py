"""A node's scheduling: SCHED_FIFO and CPU affinity from its parameters, the CPU latency
request, the warm-up mark and the garbage collector held out of the loop (:func:`prepare_loop`)."""
from __future__ import annotations

import os
import time

from cdsm_core.runtime.loop_stats import numba_kernels

from .parameters import ParameterError, declare_parameters


def parse_cpus(text: str) -> set[int]:
    """'1' or '0,1' or '0-1' -> {cpus}; '' -> set() (no affinity change)."""
    cpus: set[int] = set()
    for part in str(text).replace(' ', '').split(','):
        if not part:
            continue
        lo, _, hi = part.partition('-')
        cpus.update(range(int(lo), int(hi or lo) + 1))
    return cpus


def apply_realtime(priority: int, cpus: set[int], logger=None, this_thread_only: bool = False) -> str:
    """SCHED_FIFO at ``priority`` (0: leave the policy alone) and CPU affinity ``cpus``
    (empty: leave it) for *every thread* of this process -- the scheduler works per thread,
    and the DDS receive threads wake the executor -- and, by inheritance, for threads made
    later.  Without permission (not root, no CAP_SYS_NICE, RT throttled in a container) it
    warns and carries on with the normal scheduler.  Returns a one-line summary."""
    done = []
    if this_thread_only:      # several nodes in one process (cdsm_ros.composed): one thread each
        import threading
        tids = [threading.get_native_id()]
    else:
        tids = [int(t) for t in os.listdir('/proc/self/task')] if os.path.isdir('/proc/self/task') else [0]
    if cpus:
        try:
            valid = cpus & set(range(os.cpu_count() or 1))
            if not valid:
                raise OSError(f'none of cpus {sorted(cpus)} is available')
            for tid in tids:
                os.sched_setaffinity(tid, valid)
            done.append(f'cpus {sorted(valid)}')
        except (OSError, AttributeError) as exc:
            if logger is not None:
                logger.warning(f'cpu affinity {sorted(cpus)} not applied ({exc}); running unpinned')
    if priority > 0:
        held = hold_cpu_latency(logger)
        if held:
            done.append(held)
        try:
            for tid in tids:
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
            done.append(f'SCHED_FIFO {priority}')
        except (OSError, AttributeError) as exc:
            if logger is not None:
                logger.warning(f'real-time priority SCHED_FIFO {priority} not permitted ({exc}); '
                               'running with the normal scheduler: expect more latency')
    return ', '.join(done) or 'normal scheduler'


CPU_DMA_LATENCY = '/dev/cpu_dma_latency'
_CPU_LATENCY: list[int] = []       # the open request's file descriptor, held for the process's life


def hold_cpu_latency(logger=None, path: str = CPU_DMA_LATENCY) -> str:
    """Ask the kernel to keep every CPU out of idle states for as long as this process lives:
    a PM QoS request of 0 us on /dev/cpu_dma_latency, what cyclictest makes while it
    measures.  Why (docs/ARCHITECTURE.md, "Wake-ups"): on these VMs a CPU that went idle
    between two 4 ms ticks runs the next tick's first work several times slower.  The
    kernel drops the request when the file closes, so a killed node leaves nothing behind.
    Without permission: a warning, and the CPUs idle as before.  Returns a summary ('' if
    not held)."""
    import struct
    if _CPU_LATENCY:
        return 'CPU idle states off'
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CLOEXEC)
    except OSError as exc:
        if logger is not None:
            logger.warning(f'CPU idle states left on: cannot open {path} ({exc.strerror})')
        return ''
    try:
        os.write(fd, struct.pack('i', 0))
    except OSError as exc:
        os.close(fd)
        if logger is not None:
            logger.warning(f'CPU idle states left on: {path} refused the request ({exc.strerror})')
        return ''
    _CPU_LATENCY.append(fd)
    return 'CPU idle states off'


def declare_realtime(node) -> tuple[int, set[int]]:
    """The two scheduling parameters every node has (the bring-up sets them; default off):
    read if the node's schema declared them (declare_parameters), else declared here."""
    if node.has_parameter('realtime_priority'):
        priority = node.get_parameter('realtime_priority').value
        cpus = node.get_parameter('cpu_affinity').value
    else:
        from cdsm_core.node_parameters import Scheduling
        scheduling = declare_parameters(node, Scheduling)
        priority, cpus = scheduling.realtime_priority, scheduling.cpu_affinity
    try:
        return priority, parse_cpus(cpus)
    except ValueError:
        raise ParameterError(f'{node.get_fully_qualified_name()}: parameter \'cpu_affinity\': '
                             f'{cpus!r} is not a CPU list like 1 or 0,1 or 0-1') from None


def mark_warm(node) -> None:
    """What is compiled now is the warm-up: a kernel compiled after this is reported
    (compiled_in_loop); the objects built so far are frozen out of the collector."""
    import gc
    node._kernels = {name: (kernel, len(kernel.signatures)) for name, kernel in numba_kernels().items()}
    gc.collect()
    gc.freeze()


def prepare_loop(node, this_thread_only: bool = False) -> None:
    """Right before a node's loop: scheduling (its parameters), then ``gc.freeze()`` so the
    objects built at start (models, compiled kernels, messages) never get scanned again by
    a full garbage collection in the middle of a cycle."""
    priority, cpus = declare_realtime(node)
    summary = apply_realtime(priority, cpus, node.get_logger(), this_thread_only=this_thread_only)
    mark_warm(node)
    watch_collections(node.get_logger())
    node.get_logger().info(f'scheduling: {summary}')


def watch_collections(logger, limit: float = 0.005) -> None:
    """Log every garbage collection that takes longer than ``limit`` seconds (a pause of the
    whole node): named, not guessed at, when a cycle stalls."""
    import gc
    started = {}

    def callback(phase, info):
        if phase == 'start':
            started['t'] = time.perf_counter()
        elif 't' in started:
            took = time.perf_counter() - started.pop('t')
            if took > limit:
                logger.warning(f'garbage collection of generation {info.get("generation")} took '
                               f'{took * 1e3:.1f} ms ({info.get("collected")} collected)')
    gc.callbacks.append(callback)
