"""The `cdsm` command line: report, sim (writes readable bags), analyze, recover."""
import subprocess
import sys
from pathlib import Path

import numpy as np

from cdsm_core.io.bag_reader import read_bag

ROOT = Path(__file__).resolve().parents[1]


def cdsm(*args, cwd=ROOT):
    return subprocess.run([sys.executable, '-m', 'cdsm_core.cli', *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def test_report():
    result = cdsm('report')
    assert result.returncode == 0, result.stderr
    assert 'rank 10 of 13' in result.stdout
    assert 'min tension margin' in result.stdout


def test_sim_writes_bags_with_the_design_topics(tmp_path):
    result = cdsm('sim', '--law', 'theorem1', '--duration', '1.0', '--out', str(tmp_path))
    assert result.returncode == 0, result.stderr
    assert 'RMS ||q~||' in result.stdout
    topics = read_bag(tmp_path / 'theorem1')
    expected = {'/joint_states', '/cable_tensions', '/motor_states', '/joint_reference',
                '/tension_setpoint', '/motor_command', '/end_effector', '/end_effector_reference',
                '/high_level_controller/state', '/low_level_controller/state', '/diagnostics'}
    assert expected <= set(topics)
    joints = topics['/joint_states']
    assert len(joints.stamp) == 251                          # 0 .. 1 s every 4 ms
    assert np.allclose(np.diff(joints.stamp), 0.004)
    # every command carries the stamp of the sample it was computed from
    assert np.array_equal(topics['/motor_command'].stamp_ns, joints.stamp_ns)


def test_bad_config_is_reported(tmp_path):
    bad = tmp_path / 'robot.yaml'
    bad.write_text((ROOT / 'config' / 'robot.yaml').read_text().replace('mass: 5.0581', 'mass: -5.0'))
    result = cdsm('report', '--robot', str(bad))
    assert result.returncode == 2
    assert 'robot.links[0].mass' in result.stderr


def test_recover_refuses_a_closed_bag(tmp_path):
    assert cdsm('sim', '--law', 'pid', '--duration', '0.1', '--out', str(tmp_path)).returncode == 0
    result = cdsm('recover', str(tmp_path / 'pid'))
    assert result.returncode == 2 and 'closed cleanly' in result.stderr
