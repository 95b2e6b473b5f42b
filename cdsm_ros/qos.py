"""The QoS profile of each role a topic plays in the graph (:func:`qos_profiles`)."""
from __future__ import annotations

def qos_profiles():
    """QoS per role (see README "Topics").

    * ``stream_pub``: every 4 ms stream is published best effort, keep-last 10, volatile --
      the sensor-data convention, and the one that keeps the control loop free of its
      observers: a reliable writer whose oldest sample a reliable reader (the recorder, a
      ``ros2 topic echo``) has not acknowledged makes ``publish`` wait, up to the middleware's
      max_blocking_time; measured here as a 101 ms high-level cycle that tripped the
      watchdog under load.  Subscribers (the recorder too) then get best effort: a sample
      the reader cannot take in time is dropped, never waited for.
    * ``control_sub``: controllers and the hardware subscribe best effort, keep-last 5:
      no retransmission delays behind a stall (measured: reliable 3-hop p99 9-13 ms),
      a short queue so a descheduled reader still sees every sample it can catch up on.
    * ``trajectory``: joint_trajectory reliable, transient local, keep-last 1: the whole
      trajectory, sent once ahead of time, reaches a subscriber that joins later too.
    * ``status``: diagnostics, reliable keep-last 10 (1 Hz: a reader has 10 s to acknowledge).
    * ``status_sub``: a reader of /diagnostics on the normal scheduler (the bring-up, the
      trajectory publisher) subscribes best effort, keep-last 50: a starved reader never
      makes a node's diagnostics writer wait for its acknowledgement."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    def keep_last(depth: int, reliability, durability=DurabilityPolicy.VOLATILE) -> QoSProfile:
        return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST, reliability=reliability,
                          durability=durability)
    return {
        'stream_pub': keep_last(10, ReliabilityPolicy.BEST_EFFORT),
        'control_sub': keep_last(5, ReliabilityPolicy.BEST_EFFORT),
        'trajectory': keep_last(1, ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL),
        'status': keep_last(10, ReliabilityPolicy.RELIABLE),
        'status_sub': keep_last(50, ReliabilityPolicy.BEST_EFFORT),
    }
