"""A law added through the registry alone runs through the ROS graph: `cdsm run --law
pd_gravity` (the registry's newest law, cdsm_core/control/registry.py) for 3 s starts every
node with it, completes with no problem and matches its headless run (the bring-up's own
judgement: coverage at the drives, no trip, RMS ||q~|| against the headless run of the law;
margins for a loaded CI machine, as test_bringup.py)."""
import json
import os
import subprocess
import sys
from pathlib import Path

from capacity_gate import require_realtime_host

ROOT = Path(__file__).resolve().parents[2]


def test_pd_gravity_runs_through_the_graph(tmp_path, ros_domain):
    require_realtime_host()
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get('PYTHONPATH', ''))
    out = tmp_path / 'run'
    result = subprocess.run([sys.executable, '-m', 'cdsm_ros.bringup', '--law', 'pd_gravity', '--duration', '3',
                             '--out', str(out), '--min-commanded', '0.97', '--rms-tolerance', '0.5'],
                            env=env, cwd=ROOT, capture_output=True, text=True, timeout=180)
    assert result.returncode == 0, result.stdout + result.stderr
    summary = json.loads((out / 'summary.json').read_text())
    assert [run['law'] for run in summary] == ['pd_gravity']
    run = summary[0]
    assert run['completed'] and run['problems'] == [], run
    assert run['metrics']['trip_time'] is None and run['metrics']['commanded'] >= 0.97
    assert 'law pd_gravity' in (out / 'logs' / 'pd_gravity' / 'high_level_controller.log').read_text()
