"""A second robot from config files alone: the 2-DOF, 4-cable planar arm of config/planar2/.

Nothing in the code knows this arm: `cdsm sim` and `cdsm report` get its four files by
their generic options, and every law must track its joint-space path (type
joint_via_points) through the whole cascade and the simulated hardware, with every cable
taut, no infeasible tension distribution and no trip."""
import contextlib
import io
from pathlib import Path

import numpy as np
import pytest

from cdsm_core import cli, load_robot
from cdsm_core.control.trajectory import JointViaPointTrajectory, load_path
from cdsm_core.io.analysis.metrics import compute_metrics
from cdsm_core.io.analysis.run import load_run
from cdsm_core.io.analysis.tracking import joint_error
from cdsm_core.model.closure import box_margin, path_closure

ROOT = Path(__file__).resolve().parents[2]
PLANAR = ROOT / 'config' / 'planar2'
FILE_OPTIONS = ['--robot', str(PLANAR / 'robot.yaml'), '--experiment', str(PLANAR / 'experiment.yaml')]
SIM_OPTIONS = FILE_OPTIONS + ['--controllers', str(PLANAR / 'controllers.yaml'),
                              '--plant', str(PLANAR / 'plant.yaml')]
LAWS = ('theorem1', 'theorem2', 'pid')


def run_cli(*argv) -> tuple[int, str]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = cli.main(list(argv))
    return code, out.getvalue()


@pytest.fixture(scope='module')
def arm():
    robot = load_robot(PLANAR / 'robot.yaml')
    return robot, load_path(PLANAR / 'experiment.yaml', robot)


@pytest.fixture(scope='module')
def sim(tmp_path_factory):
    out = tmp_path_factory.mktemp('planar2')
    code, text = run_cli('sim', *SIM_OPTIONS, '--law', 'all', '--out', str(out))
    assert code == 0, text
    runs = {law: load_run(out / law, law) for law in LAWS}
    return text, runs, {law: compute_metrics(run, robot=load_robot(PLANAR / 'robot.yaml'))
                        for law, run in runs.items()}


def test_the_files_describe_a_two_joint_four_cable_arm(arm):
    robot, trajectory = arm
    assert (robot.n, robot.m) == (2, 4)
    assert isinstance(trajectory, JointViaPointTrajectory)
    assert trajectory.duration == pytest.approx(10.0)


def test_force_closed_along_its_path(arm):
    """Any joint torque within the experiment file's box around the nominal inverse
    dynamics is produced with every tension strictly inside the bounds, all along the path
    (an LP per sample), and the arm can be held at rest anywhere between q_d(0) and the
    initial error the run starts from."""
    robot, trajectory = arm
    box = cli.closure_box(PLANAR / 'experiment.yaml', robot.n)
    assert len(box) == 2 and min(box) > 0
    result = path_closure(robot, trajectory.table(0.05), box)
    assert result['min_margin'] > 120.0, result   # 155 N with the files as committed
    offset = np.asarray(trajectory.spec.initial_offset, float)
    for fraction in np.linspace(0.0, 1.0, 4):
        q = trajectory.q0 + fraction * offset
        margin = box_margin(robot.structure_matrix(q), robot.gravity(q), robot.cables.tension_min,
                            robot.cables.tension_max, box)
        assert margin > 120.0, (q, margin)


def test_every_law_tracks_its_path(sim):
    _, runs, metrics = sim
    for law in LAWS:
        t, _, _, q_tilde = joint_error(runs[law])
        error = np.linalg.norm(q_tilde, axis=1)
        assert error[0] > 0.2                                   # 0.15 rad on each joint
        late = t > 9.0                                          # the hold at the last point
        assert error[late].max() < 0.2 * error[0], law          # converged, not just bounded
    # the adaptive laws track better than the model-free PID
    assert metrics['theorem1'].q_rms_after_1s < metrics['pid'].q_rms_after_1s


def test_no_slack_cable_no_infeasible_cycle_no_trip(sim):
    text, _, metrics = sim
    for law in LAWS:
        m = metrics[law]
        assert m.tension_min >= 20.0 and m.tension_max <= 500.0, (law, m.tension_min, m.tension_max)
        assert m.infeasible == 0, law
        assert np.isnan(m.trip_time) and m.stale_holds == 0, law
        assert m.commanded > 0.99, law
    assert text.count('no trip') == 3


def test_table_and_figures_claim_no_switch_and_no_p2(sim, tmp_path, monkeypatch):
    """The bag names its path (joint_via_points): the "after" metrics start at the last via
    point, and neither the table nor a figure speaks of a switch, P0, P1 or P2."""
    import matplotlib.axes
    import matplotlib.figure
    from cdsm_core.io.analysis.figures import plot_runs
    from cdsm_core.io.analysis.table import format_table
    text, runs, metrics = sim
    last_via = 9.0                                              # config/planar2/experiment.yaml
    for law in LAWS:
        m = metrics[law]
        assert runs[law].trajectory.kind == 'joint_via_points' and m.trajectory == 'joint_via_points'
        assert m.switch_time == last_via and m.switch_event == 'last via point'
        t, _, _, q_tilde = joint_error(runs[law])
        error = np.linalg.norm(q_tilde, axis=1)
        assert m.q_max_after_switch == error[t >= last_via].max()
    table = format_table([metrics[law] for law in LAWS])
    for shown in (text, table):                                 # what cdsm sim printed, and the table
        assert 'after the last via point (t >= 9 s)' in shown and 'EE error over the final hold' in shown
        assert 'switch' not in shown and 'P2' not in shown and 'plug' not in shown.lower()
    words = []
    for method in ('annotate', 'set_title', 'set_xlabel', 'set_ylabel', 'suptitle', 'legend', 'text'):
        owner = matplotlib.figure.Figure if method == 'suptitle' else matplotlib.axes.Axes
        original = getattr(owner, method)

        def spy(self, *args, _original=original, **kwargs):
            words.extend(str(a) for a in args if isinstance(a, str))
            return _original(self, *args, **kwargs)
        monkeypatch.setattr(owner, method, spy)
    written = plot_runs([runs[law] for law in LAWS], tmp_path, load_robot(PLANAR / 'robot.yaml'))
    assert {'paths.png', 'joint_error.png', 'trajectories.png'} <= {p.name for p in written}
    assert 'Norm of the joint-tracking error (dotted: last via point)' in words
    said = ' '.join(words)
    assert not any(name in said for name in ('P0', 'P1', 'P2', 'switch', 'plug'))


def test_report_runs_on_the_planar_arm(tmp_path):
    code, text = run_cli('report', *FILE_OPTIONS)
    assert code == 0
    assert 'n = 2 joints, m = 4 cables' in text and 'min tension margin' in text
    # without its torque box the report says which field is missing, in which file
    bare = tmp_path / 'experiment.yaml'
    bare.write_text((PLANAR / 'experiment.yaml').read_text().split('\nclosure:')[0])
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code, _ = run_cli('report', '--robot', str(PLANAR / 'robot.yaml'), '--experiment', str(bare))
    assert code == 2 and 'closure.torque_box' in err.getvalue() and str(bare) in err.getvalue()


@pytest.mark.parametrize('option, field', [('--plant', 'plant.truth.viscous_friction'),
                                           ('--controllers', 'theorem1.Lambda'),
                                           ('--experiment', 'trajectory.type')])
def test_a_prototype_file_on_the_planar_arm_names_file_and_field(tmp_path, option, field):
    """The easy mistake: one of the prototype's files (sized for n = 3, m = 6) left in."""
    options = list(SIM_OPTIONS)
    prototype = ROOT / 'config' / Path(options[options.index(option) + 1]).name
    options[options.index(option) + 1] = str(prototype)
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code, _ = run_cli('sim', *options, '--law', 'theorem1', '--duration', '0.1', '--out', str(tmp_path))
    assert code == 2
    assert f'{prototype}: {field}:' in err.getvalue(), err.getvalue()
