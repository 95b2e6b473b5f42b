"""What the bag modules share: the error, the rosbags Jazzy typestore, stamps and offered QoS.

The bag modules by job: :mod:`cdsm_core.io.topics` (the topic contract),
:mod:`cdsm_core.io.cdr` (fixed-layout CDR templates), :mod:`cdsm_core.io.bag_writer`,
:mod:`cdsm_core.io.bag_reader`, :mod:`cdsm_core.io.bag_recovery` (a bag whose writer was
killed).  No ROS import anywhere: messages are built and (de)serialized with rosbags.
"""
from __future__ import annotations

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.typesys import Stores, get_typestore

__all__ = ['BagError', 'typestore', 'stamp_to_ns', 'ns_to_stamp', 'qos_profile', 'DEFAULT_QOS']


class BagError(RuntimeError):
    """A bag cannot be written, read or recovered; the message says which file and why."""


_TYPESTORE = None


def typestore():
    """The shared rosbags typestore for ROS 2 Jazzy (built once)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def stamp_to_ns(t: float) -> int:
    """Seconds (float) -> integer nanoseconds, rounded to the nearest ns."""
    return int(round(float(t) * 1e9))


def ns_to_stamp(ns: int) -> tuple[int, int]:
    """Integer nanoseconds -> (sec, nanosec) of builtin_interfaces/Time."""
    sec, nsec = divmod(int(ns), 1_000_000_000)
    if not -2**31 <= sec < 2**31:
        raise ValueError(f'stamp {ns} ns is outside builtin_interfaces/Time (int32 seconds)')
    return sec, nsec


# rmw's "infinite" duration as rosbag2 writes it in metadata.yaml
_INFINITE = QosTime(9223372036, 854775807)


def qos_profile(reliability: str = 'reliable', depth: int = 10, durability: str = 'volatile',
                history: str = 'keep_last') -> Qos:
    """A rosbags Qos (the offered QoS stored with a connection) from readable names.

    The enum values coincide with rclpy's, so ``Qos`` converts to ``QoSProfile`` by value."""
    try:
        return Qos(QosHistory[history.upper()], int(depth), QosReliability[reliability.upper()],
                   QosDurability[durability.upper()], _INFINITE, _INFINITE,
                   QosLiveliness.AUTOMATIC, _INFINITE, False)
    except KeyError as err:
        raise ValueError(f'unknown QoS policy value {err.args[0]!r}') from None


#: rclpy's default publisher profile (reliable, keep last 10, volatile).
DEFAULT_QOS = qos_profile()
