"""The arm picture (cdsm_core/io/arm_figure.py) draws the model's own geometry: its chain ends at
the plug the kinematics report, its cable segments add up to the cable lengths the compiled
kernel computes and join end to start, and the command writes a PNG."""
from pathlib import Path

import numpy as np

from cdsm_core import generated_robot, load_robot
from cdsm_core.control.trajectory import load_path
from cdsm_core.io.arm_figure import arm_chain, cable_segments, main

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / 'config'


def test_chain_and_cables_are_the_models():
    robot = load_robot(CONFIG / 'robot.yaml')
    trajectory = load_path(CONFIG / 'experiment.yaml', robot)
    for t in (0.0, 2.5, 5.0, 9.0):
        q = trajectory.sample(t)[0]
        chain = arm_chain(robot, q)
        assert chain.shape == (robot.n + 2, 3)
        b, c = robot.plane_axes
        np.testing.assert_allclose(chain[-1, [b, c]], robot.end_effector_planar(q)[:2], atol=1e-12)
        starts, ends, cable = cable_segments(robot, q)
        drawn = np.bincount(cable, weights=np.linalg.norm(ends - starts, axis=1), minlength=robot.m)
        np.testing.assert_allclose(drawn, robot.cable_lengths(q), rtol=1e-9)
        same = cable[1:] == cable[:-1]               # each cable's segments join end to start
        np.testing.assert_allclose(ends[:-1][same], starts[1:][same], atol=1e-12)


def test_any_robot_links_drawn_end_to_end():
    robot = generated_robot(6)
    q = np.linspace(-0.3, 0.3, robot.n)
    chain = arm_chain(robot, q)
    links = np.linalg.norm(np.diff(chain[1:], axis=0), axis=1)
    assert np.all(links > 0) and len(links) == robot.n


def test_the_command_writes_a_png(tmp_path, capsys):
    out = tmp_path / 'arm.png'
    assert main(['--out', str(out), '--at', '5.0']) == 0
    assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert str(out) in capsys.readouterr().out
