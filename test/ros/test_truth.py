"""The plant's truth on a topic (/hardware_node/truth, /hardware_node/truth_tensions), for
analysis only: no node but the recorder subscribes to it -- in the node sources and on a
running graph -- and the recorder records it with the contract's layout.

One short `cdsm run` (the test_bringup.py harness) on its own ROS_DOMAIN_ID; a probe in this
process reads the graph's endpoints mid-run.  Function, not timing."""
import os
import re
from pathlib import Path

import numpy as np

from cdsm_core.io import topics as T
from test_bringup import BringUp
from capacity_gate import require_realtime_host

ROOT = Path(__file__).resolve().parents[2]


def test_no_node_source_subscribes_to_the_truth():
    """Only the hardware node names the truth topics among the nodes; the control laws and the
    runtime never do (the recorder records every topic without naming them)."""
    # the contract's constants, or the names written as strings (prose in docstrings aside)
    names = re.compile(r"\bTRUTH(_TENSIONS)?\b|\bANALYSIS_ONLY\b|['\"](/?hardware_node/|~/)truth")
    for folder in ('cdsm_ros', 'cdsm_core/control', 'cdsm_core/runtime'):
        for path in sorted((ROOT / folder).glob('*.py')):
            text = path.read_text()
            for call in re.findall(r'create_subscription\([^)]*\)', text, re.S):
                assert 'truth' not in call.lower(), (path, call)
            if path.name == 'hardware_node.py':
                continue
            found = [match.group(0) for match in names.finditer(text)]
            assert not found, f'{path.relative_to(ROOT)} names {found}: the truth is for analysis only'


def endpoints(domain: int, run: BringUp) -> dict:
    """{topic: (publisher nodes, subscriber nodes)} of the truth topics, seen mid-run."""
    import rclpy
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node('test_truth_probe', context=context)
    try:
        run.wait_for_time(1.0)          # the graph is up and running; discovery has settled
        return {topic: ({i.node_name for i in node.get_publishers_info_by_topic(topic)},
                        {i.node_name for i in node.get_subscriptions_info_by_topic(topic)})
                for topic in T.ANALYSIS_ONLY}
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


def test_the_truth_is_published_recorded_and_read_by_no_controller(tmp_path, ros_domain):
    require_realtime_host()
    from cdsm_core.io.bag_reader import read_bag
    run = BringUp(tmp_path / 'run', ros_domain, 2.5)
    try:
        seen = endpoints(ros_domain, run)
        code, stdout, stderr, summary = run.finish()
    finally:
        run.kill()
    assert code == 0, stdout + stderr
    for topic, (publishers, subscribers) in seen.items():
        assert publishers == {'hardware_node'}, (topic, publishers)
        assert subscribers == {'recorder'}, (topic, subscribers)     # no controller, no other node
    data = read_bag(run.out / 'theorem1')
    assert T.layout_problems(data) == []
    truth, tensions, measured = data[T.TRUTH], data[T.TRUTH_TENSIONS], data[T.JOINT_STATES]
    assert list(truth.names) == list(measured.names)
    assert truth.position.shape[1] == 3 and tensions.effort.shape[1] == 6
    assert truth.position.shape[0] > 0.9 * measured.position.shape[0]
    # stamped like the samples: the same stamps, and the encoders read the true q with noise
    common, a, b = np.intersect1d(truth.stamp_ns, measured.stamp_ns, return_indices=True)
    assert common.size > 0.9 * truth.stamp_ns.size
    difference = np.abs(truth.position[a] - measured.position[b])
    assert 0.0 < difference.max() < 0.01
