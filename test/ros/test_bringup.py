"""`cdsm run` (cdsm_ros.bringup) when nodes stall or die mid-run, with real processes.

Each test runs one short law-run through the bring-up on its own ROS_DOMAIN_ID, reads its
progress lines for the node PIDs and the experiment time, and signals a node mid-run:

* the trajectory publisher stopped (SIGSTOP) for 2 s and later killed: the high level
  holds the trajectory, so the run completes with no trip, and the loss is reported;
* the high level, or the low level, killed: the hardware's watchdog trips, the bag is
  closed (recovered if need be) and analysed, and `cdsm run` exits non-zero naming the
  watchdog and the dead node;
* the robot-state node killed: noted, the run completes, the plug-pose metrics are whole.

Margins are for a loaded CI machine (the soak benchmark holds the strict figures)."""
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from capacity_gate import require_realtime_host

ROOT = Path(__file__).resolve().parents[2]


class BringUp:
    def __init__(self, out: Path, domain: int, duration: float):
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
                   PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get('PYTHONPATH', ''),
                   PYTHONUNBUFFERED='1')
        self.out = out
        self.proc = subprocess.Popen(
            [sys.executable, '-m', 'cdsm_ros.bringup', '--law', 'theorem1', '--out', str(out),
             '--duration', str(duration), '--min-commanded', '0.97', '--rms-tolerance', '0.5'],
            env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            start_new_session=True)
        self.pids: dict[str, int] = {}
        self.lines: list[str] = []

    def wait_for_time(self, t: float, timeout: float = 120.0) -> None:
        """Read progress lines until experiment time t (the bring-up prints it every second)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            line = self.proc.stdout.readline()
            if not line:
                raise AssertionError('bring-up ended early:\n' + ''.join(self.lines))
            self.lines.append(line)
            if ' started ' in line and not self.pids:
                self.pids = {name: int(pid) for name, pid in re.findall(r'(\w+) \((\d+)\)', line)}
            found = re.search(r't = +(-?[\d.]+) /', line)
            if found and float(found.group(1)) >= t:
                return
        raise AssertionError('no progress:\n' + ''.join(self.lines))

    def signal(self, node: str, sig) -> None:
        os.kill(self.pids[node], sig)

    def finish(self, timeout: float = 120.0):
        stdout, stderr = self.proc.communicate(timeout=timeout)
        self.lines.append(stdout)
        summary = json.loads((self.out / 'summary.json').read_text())
        return self.proc.returncode, ''.join(self.lines), stderr, summary[0]

    def kill(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait()


@pytest.fixture
def bringup(tmp_path, ros_domain):
    require_realtime_host()
    runs = []

    def start(duration: float) -> BringUp:
        runs.append(BringUp(tmp_path / 'run', ros_domain, duration))
        return runs[-1]
    yield start
    for run in runs:      # a failed test must not leave a graph running
        run.kill()
        for pid in run.pids.values():
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def test_a_stopped_then_killed_trajectory_publisher_does_not_affect_the_run(bringup):
    run = bringup(duration=6.0)
    run.wait_for_time(1.0)
    run.signal('trajectory_publisher', signal.SIGSTOP)
    time.sleep(2.0)
    run.signal('trajectory_publisher', signal.SIGCONT)
    run.wait_for_time(4.0)
    run.signal('trajectory_publisher', signal.SIGKILL)
    code, stdout, stderr, summary = run.finish()
    assert code == 0, stdout + stderr
    assert summary['completed'] and summary['problems'] == [], summary
    assert any('trajectory_publisher died' in note and 'SIGKILL' in note for note in summary['notes'])
    assert 'trajectory_publisher died' in stdout
    metrics = summary['metrics']
    assert metrics['trip_time'] is None and metrics['commanded'] >= 0.97
    assert metrics['duration'] >= 5.9          # the high level kept sampling to the end


@pytest.mark.parametrize('node', ['high_level_controller', 'low_level_controller'])
def test_a_killed_controller_trips_the_watchdog_and_fails_the_run(bringup, node):
    run = bringup(duration=5.0)
    run.wait_for_time(2.0)
    run.signal(node, signal.SIGKILL)
    code, stdout, stderr, summary = run.finish()
    assert code == 1, stdout + stderr
    failed = [line for line in stderr.splitlines() if line.startswith('FAILED theorem1')]
    assert len(failed) == 1, stderr
    assert f'{node} died' in failed[0] and 'SIGKILL' in failed[0] and 'watchdog' in failed[0], failed
    assert (run.out / 'theorem1' / 'metadata.yaml').is_file()     # bag closed (or recovered)
    metrics = summary['metrics']
    assert metrics is not None and metrics['trip_time'] is not None, summary
    assert 2.0 <= metrics['trip_time'] <= 4.5
    assert 'watchdog' in metrics['trip_reason']


def test_a_killed_robot_state_node_is_noted_and_spoils_no_metric(bringup):
    """The robot-state node (end_effector, robot_markers) is outside the cycle: killed mid-run,
    the run completes with no trip, the death is noted, and the plug-pose metrics still come
    out (the analysis computes them from joint_states, not from end_effector)."""
    run = bringup(duration=4.0)
    run.wait_for_time(1.0)
    run.signal('robot_state_node', signal.SIGKILL)
    code, stdout, stderr, summary = run.finish()
    assert code == 0, stdout + stderr
    assert summary['completed'] and summary['problems'] == [], summary
    assert any('robot_state_node died' in note and 'SIGKILL' in note for note in summary['notes'])
    metrics = summary['metrics']
    assert metrics['trip_time'] is None and metrics['commanded'] >= 0.97
    # [m], over the whole run: against the same law's headless run of the same length, with
    # the bring-up's own --rms-tolerance here (0.5); the first seconds' transient from the
    # initial offset makes it ~50 mm in both, so a fixed 50 mm bound failed on a slow VM
    from cdsm_core.sim.experiment import ExperimentFiles, run_law
    files = ExperimentFiles(*(ROOT / 'config' / f'{name}.yaml' for name in ('robot', 'experiment', 'controllers', 'plant')))
    headless = run_law('theorem1', files, duration=4.0)
    tip_error = np.linalg.norm(np.array(headless.ee_pose)[:, :3] - np.array(headless.ee_reference)[:, :3], axis=1)
    headless_rms = float(np.sqrt(np.mean(tip_error ** 2)))
    assert metrics['ee_rms'] is not None and 0.0 < metrics['ee_rms'] < 1.5 * headless_rms, (
        metrics['ee_rms'], headless_rms)
    # the bag's /end_effector stops where the node died; the metric's plug pose does not
    from cdsm_core.io.analysis.run import load_run
    from cdsm_core.io.analysis.tracking import path_error
    from cdsm_core.model.robot_file import load_robot
    recorded = load_run(run.out / 'theorem1')
    poses = recorded.get('/end_effector')
    assert poses is None or poses.stamp.max() - recorded.t0 < 2.5
    assert path_error(recorded, load_robot(ROOT / 'config' / 'robot.yaml'))['t'].max() > 3.9


def test_another_robots_files_reach_every_node_and_a_bad_one_stops_the_run_before_any_motion(tmp_path):
    """`cdsm run --robot/--experiment/--controllers/--plant/--hardware-backend`: each node's
    config-file parameters and the backend are the files given (the parameter file the
    bring-up writes), and a malformed robot config ends the run with exit 2 naming the
    field before any node starts (no process, no bag).  Not a real-time test."""
    import yaml
    from types import SimpleNamespace
    from cdsm_core.node_parameters import (HardwareParameters, HighLevelParameters, LowLevelParameters,
                                           RobotStateParameters, TrajectoryPublisherParameters)
    from cdsm_core.config import settings
    from cdsm_ros.bringup_parameters import overlay
    folder = ROOT / 'config' / 'generated3'
    args = SimpleNamespace(control_cpus='', other_cpus='', realtime=True, reference=False,
                           robot=str(folder / 'robot.yaml'), experiment=str(folder / 'experiment.yaml'),
                           controllers=str(folder / 'controllers.yaml'), plant=str(folder / 'plant.yaml'),
                           hardware_backend='my_arm.driver:MyArm')
    written = yaml.safe_load(overlay('theorem1', args, tmp_path / 'overlay.yaml').read_text())
    expected = {'robot_config': 'robot.yaml', 'experiment_config': 'experiment.yaml',
                'controller_config': 'controllers.yaml', 'plant_config': 'plant.yaml'}
    schemas = {'trajectory_publisher': TrajectoryPublisherParameters, 'high_level_controller': HighLevelParameters,
               'low_level_controller': LowLevelParameters, 'hardware_node': HardwareParameters,
               'robot_state_node': RobotStateParameters}
    for node, schema in schemas.items():          # every config-file parameter the node has
        params = written[node]['ros__parameters']
        for field, _ in settings(schema):
            if field.name in expected:
                assert params.get(field.name) == str(folder / expected[field.name]), (node, field.name, params)
    assert written['hardware_node']['ros__parameters']['hardware_backend'] == 'my_arm.driver:MyArm'

    bad = tmp_path / 'robot.yaml'
    bad.write_text((folder / 'robot.yaml').read_text().replace('mass: 2.0', 'mass: -2.0', 1))
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get('PYTHONPATH', ''))
    done = subprocess.run([sys.executable, '-m', 'cdsm_ros.bringup', '--robot', str(bad), '--law', 'theorem1',
                           '--out', str(tmp_path / 'run')], env=env, cwd=ROOT, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 2, (done.stdout, done.stderr)
    assert 'configuration error' in done.stderr and 'mass' in done.stderr, done.stderr
    assert not (tmp_path / 'run').exists()        # nothing started, nothing recorded
