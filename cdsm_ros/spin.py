"""A node's process: rclpy.init with the middleware settings and a stop flag for SIGINT /
SIGTERM, a node's main() (:func:`run_node`, :func:`run_with_stop_flag`) and the spin loop
(:func:`running`, :func:`spin_until`, :func:`wait_and_take`)."""
from __future__ import annotations

import sys
import time

from .parameters import ParameterError
from .realtime import prepare_loop
from .transport import apply_middleware_environment


def init_rclpy(args=None) -> None:
    """rclpy.init with the middleware settings above and without rclpy's signal handlers
    (the callers install their own: a signal only sets a flag the loops check)."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    apply_middleware_environment()
    rclpy.init(args=args if args is not None else sys.argv, signal_handler_options=SignalHandlerOptions.NO)


def init_with_stop_flag(args=None) -> list[int]:
    """rclpy.init (init_rclpy); SIGINT/SIGTERM only append to the returned
    list, which the node's loop checks (an exception raised inside a write could corrupt
    a bag chunk or leave a message half sent)."""
    import signal
    init_rclpy(args)
    stop: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: stop.append(signum))
    return stop


def close_node(node) -> None:
    """The end of every node's main(): close what it holds (bag, plant), destroy it, and
    shut rclpy down if still up."""
    import rclpy
    if node is not None:
        close = getattr(node, 'close', None)
        if close is not None:
            close()
        node.destroy_node()
    if rclpy.ok():
        rclpy.shutdown()


def run_node(make_node, args=None) -> int:
    """rclpy.init, build the node (a ParameterError/ConfigError exits 2 before any motion),
    spin it with its own ``run(executor)`` loop, shut down cleanly on SIGINT/SIGTERM."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    from cdsm_core.config import ConfigError

    import signal
    # SIGINT/SIGTERM only set the stop flag the loops check (running()): a signal never
    # lands inside a callback halfway through a cycle or a publish.
    init_rclpy(args)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: _STOP.append(signum))
    node = None
    code = 0
    try:
        node = make_node()
        if getattr(node, 'p', None) is not None and getattr(node.p, 'autostart', False):
            node.start()                 # a managed node: configure + activate now
        executor = EventsExecutor()
        executor.add_node(node)
        prepare_loop(node)
        node.run(executor)
    except (ParameterError, ConfigError) as exc:
        print(f'[FATAL] {exc}', file=sys.stderr, flush=True)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise
        # a signal shut the context down in the middle of a cycle (publish on an invalid context)
    finally:
        if node is not None:
            try:
                node.destroy_node()
            except Exception:
                pass
        if rclpy.ok():
            rclpy.shutdown()
    return code



def run_with_stop_flag(make_node, body, args=None) -> int:
    """The main() of a node that runs its own loop outside the cycle (the recorder, the
    player): rclpy.init with the stop flag (init_with_stop_flag), build the node, then
    ``body(node, stop)`` until it returns; close the node (close_node) whatever happened.
    Exit 0, or 2 on a bad parameter (before the node does anything)."""
    stop = init_with_stop_flag(args)   # SIGINT/SIGTERM end the body's loop, never mid-write
    node = None
    code = 0
    try:
        node = make_node()
        body(node, stop)
    except ParameterError as err:
        print(f'[FATAL] {err}', file=sys.stderr, flush=True)
        code = 2
    finally:
        close_node(node)
    return code


_STOP: list = []


def running() -> bool:
    """False once SIGINT/SIGTERM arrived (or the context was shut down)."""
    import rclpy
    return not _STOP and rclpy.ok()


def spin_until(executor, node, deadline_mono_ns: int) -> None:
    """Handle callbacks until the monotonic deadline (the pattern of every node's loop)."""
    remaining = deadline_mono_ns - time.monotonic_ns()
    if remaining <= 0:  # catching up: still take what has arrived
        executor.spin_once(timeout_sec=0.0)
        return
    while running() and remaining > 0:
        executor.spin_once(timeout_sec=remaining * 1e-9)
        remaining = deadline_mono_ns - time.monotonic_ns()


def wait_and_take(executor, take_period: float, progress, timeout: float) -> None:
    """One iteration of a loop outside the cycle: with a ``take_period``, sleep it and then
    take what has queued (take_queued); without, wait up to ``timeout`` for one event."""
    if take_period:
        time.sleep(take_period)
        take_queued(executor, progress)
    else:
        executor.spin_once(timeout_sec=timeout)


def take_queued(executor, progress, limit: int = 100_000) -> None:
    """Handle what has queued, without waiting: spin_once(0) until a call moves ``progress()``
    (a count the node's callbacks raise) no further, or ``limit`` calls.  An event that
    counts nothing (a timer, a service reply) ends the take; what is behind it waits for the
    next one.  For nodes outside the cycle that wake every period rather than per message."""
    for _ in range(limit):
        before = progress()
        executor.spin_once(timeout_sec=0.0)
        if progress() == before:
            return
