"""The nodes' /diagnostics report (cdsm_ros/diagnostics.py Diagnostics): between ticks the node's
own status goes out first and its devices' on the next call, so neither half holds a tick
past its period; a direct publish (a state change) sends the whole report in one message.
The publisher is replaced by a list: what is checked is which statuses go out when."""
import time

import pytest

from cdsm_core.runtime.device_status import DeviceStatus
from cdsm_core.runtime.loop_stats import LoopStats


@pytest.fixture
def diagnostics(ros_domain):
    import rclpy
    from cdsm_ros.diagnostics import Diagnostics
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    node = rclpy.create_node('diagnostics_probe', context=context)
    diag = Diagnostics(node, LoopStats(0.004), [], period=1.0)
    diag.devices = lambda: [DeviceStatus(f'drive motor_{i}', f'motor_{i}', 0, 'ok', {'torque': 0.5 * i})
                            for i in range(1, 4)]
    sent = []
    diag.pub = type('Recorder', (), {'publish': lambda self, msg: sent.append([s.name for s in msg.status])})()
    yield diag, sent
    node.destroy_node()
    context.try_shutdown()


def test_the_report_goes_out_in_two_halves_between_ticks(diagnostics):
    diag, sent = diagnostics
    now = time.monotonic_ns()
    diag.maybe_publish(now)                         # not due yet: nothing
    assert sent == []
    due = diag.next_ns
    diag.maybe_publish(due)                         # due: the node's own status only
    assert sent[0] == ['/diagnostics_probe: loop']
    diag.maybe_publish(due + 4_000_000)             # the next tick: the devices
    assert sent[1] == ['drive motor_1', 'drive motor_2', 'drive motor_3']
    diag.maybe_publish(due + 8_000_000)             # then nothing until the next period
    assert len(sent) == 2
    diag.maybe_publish(diag.next_ns)
    assert sent[2] == ['/diagnostics_probe: loop'] and len(sent) == 3


def test_a_direct_publish_sends_the_whole_report_at_once(diagnostics):
    diag, sent = diagnostics
    diag.maybe_publish(diag.next_ns)                # first half out ...
    diag.publish()                                  # ... a state change: everything, now
    assert sent[1] == ['/diagnostics_probe: loop', 'drive motor_1', 'drive motor_2', 'drive motor_3']
    diag.maybe_publish(diag.next_ns - 1)            # the pending half was in it: not sent again
    assert len(sent) == 2
