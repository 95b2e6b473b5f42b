"""cdsm_core.io.analysis.cli: ``cdsm analyze`` prints the table, writes the figures and the
JSON, and rejects what is not a bag."""
import json

import numpy as np
import pytest
from synthetic_bags import DT, JOINTS, ROBOT, T0, T_END, truth

from cdsm_core.io.analysis.cli import analyze_main
from cdsm_core.io.bag_writer import BagWriter


def test_figures_and_cli(synthetic, tmp_path, capsys):
    path, robot, _ = synthetic
    other = tmp_path / 'theorem1'
    t = np.arange(0, T_END + DT / 2, DT)
    q_d, e1 = truth(t)
    with BagWriter(other, custom_data={'cdsm.law': 'theorem1'}) as bag:
        bag.joint_states('/joint_states', T0 + t, JOINTS, q_d - np.column_stack([0.5 * e1, 0 * t, 0 * t]))
        bag.joint_trajectories('/joint_reference', T0 + t, JOINTS, q_d)
    out = tmp_path / 'figs'
    js = tmp_path / 'm.json'
    rc = analyze_main([str(path), str(other), '--out', str(out), '--robot', str(ROBOT), '--json', str(js)])
    assert rc == 0
    text = capsys.readouterr().out
    header = text.splitlines()[0].split()
    assert header == ['metric', 'theorem2', 'theorem1']
    row = next(line for line in text.splitlines() if line.startswith('RMS ||q~|| whole run'))
    rms2, rms1 = (float(v) for v in row.split()[-2:])
    assert rms2 == pytest.approx(2 * rms1, rel=1e-3)
    names = {p.name for p in out.iterdir()}
    assert {'paths.png', 'joint_error.png', 'parameter_error.png', 'zeta_hat.png', 'trajectories.png',
            'tensions_theorem2.png'} <= names
    for name in names:
        data = (out / name).read_bytes()
        assert data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) > 10_000
    metrics = json.loads(js.read_text())
    assert [m['label'] for m in metrics] == ['theorem2', 'theorem1']


def test_cli_rejects_a_path_that_is_not_a_bag(tmp_path, capsys):
    (tmp_path / 'empty').mkdir()
    assert analyze_main([str(tmp_path / 'empty'), '--no-figures']) == 2
    err = capsys.readouterr().err
    assert 'is not a rosbag2 bag' in err and 'empty' in err
    assert analyze_main([str(tmp_path / 'missing'), '--no-figures']) == 2
    assert 'no such bag' in capsys.readouterr().err
