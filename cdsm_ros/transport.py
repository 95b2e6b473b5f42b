"""The middleware settings every cdsm process starts with: no Fast DDS shared-memory
transport (:func:`middleware_environment`, why below)."""
from __future__ import annotations

import os

from .parameters import config_path


# Fast DDS's shared-memory transport blocks a publish when it first reaches a new reader
# process: opening that reader's port runs a health check that sleeps a third of a second
# (healthy_check_timeout_ms / 3) while any of the port's listener threads has not ticked
# since the middleware's watchdog last looked -- an idle listener ticks only every 333 ms.
# Measured here: 248-666 ms hardware ticks and controller cycles, watchdog trips at
# t = 0.2 s, whenever a node first sent to a process it had not sent to before (the
# recorder, the bring-up, the hardware once the first motor command went out), and it
# would hit any `ros2 topic echo` started on a live graph.  A UDP send on the loopback
# never waits for a reader, so every cdsm process leaves shared memory out:
# * automatic discovery range LOCALHOST (or ROS_LOCALHOST_ONLY=1): rmw_fastrtps then
#   always adds shared memory to its own loopback UDP, so the same range is rebuilt by
#   hand: range SUBNET over one UDPv4 transport whitelisted to 127.0.0.1
#   (config/fastdds_udp_loopback.xml) with 127.0.0.1 as a static peer -- nothing leaves
#   the machine, as before;
# * any other range: Fast DDS's builtin transports set to UDPv4 only.
# Other processes (ros2cli, a viewer) keep their defaults and reach the nodes over UDP.
# A profiles file or FASTDDS_BUILTIN_TRANSPORTS set by the user is left alone.
# docs/INTERFACES.md.
UDP_LOOPBACK_PROFILE = 'fastdds_udp_loopback.xml'


def middleware_environment(environ=None) -> dict:
    """The environment variables init_rclpy sets for the middleware (see above; None:
    unset), computed from ``environ`` (default: this process's)."""
    env = os.environ if environ is None else environ
    if any(env.get(name) for name in ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE',
                                      'FASTDDS_BUILTIN_TRANSPORTS')):
        return {}
    localhost = (env.get('ROS_AUTOMATIC_DISCOVERY_RANGE', '').upper() == 'LOCALHOST'
                 or (not env.get('ROS_AUTOMATIC_DISCOVERY_RANGE') and env.get('ROS_LOCALHOST_ONLY') == '1'))
    if not localhost:
        return {'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'}
    peers = [p for p in env.get('ROS_STATIC_PEERS', '').split(';') if p]
    return {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'ROS_LOCALHOST_ONLY': None,   # None: unset
            'ROS_STATIC_PEERS': ';'.join(peers + ['127.0.0.1']),
            'FASTRTPS_DEFAULT_PROFILES_FILE': config_path(UDP_LOOPBACK_PROFILE)}


def apply_middleware_environment() -> None:
    """Set (or unset) this process's variables as :func:`middleware_environment` says;
    before rclpy.init, which reads them."""
    for name, value in middleware_environment().items():
        if value is None:
            os.environ.pop(name, None)
        else:
            os.environ[name] = value
