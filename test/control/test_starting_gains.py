"""`cdsm gains` (cdsm_core/control/starting_gains.py): starting gains from a robot's own model.

Each rule is checked against an independent computation of what it claims -- the slider-cable
mode from the drive's numbers by hand, the modes of M^-1 K as a generalized eigenproblem
(scipy), the lightest mode of M -- and the gains against what they are for: the generated
3-link arm (config/generated3/), which nobody tuned, runs the paper's comparison headless
with them without a trip, every sample commanded, judged from its bags by the analysis the
CLI uses."""
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.linalg import eigh

from cdsm_core.config import CONTROL_PERIOD
from cdsm_core.control import registry
from cdsm_core.control.starting_gains import (MODE_SPREAD_WARNING, PID_DAMPING_MODE, PID_GRAVITY_SHARE,
                                              PID_INTEGRAL_RATE, PID_INTEGRAL_STEP, PID_STIFFNESS_MODE,
                                              ROBUST_MODE, THEOREM_DAMPING_MODE, controllers_yaml, derive)
from cdsm_core.control.trajectory import load_path
from cdsm_core.model.generated import generated_robot
from cdsm_core.model.robot_file import load_robot

ROOT = Path(__file__).resolve().parents[2]
GENERATED = ROOT / 'config' / 'generated3'
ROUNDING = 0.06          # the files carry two significant digits


def setup(folder: Path):
    robot = load_robot(folder / 'robot.yaml')
    return robot, load_path(folder / 'experiment.yaml', robot).table(CONTROL_PERIOD)


def path_masses(robot, table, every=5):
    return [robot.mass_matrix(q) for q in np.asarray(table['q'])[::every]]


def gravity_jacobian(robot, q, h=1e-5):
    """dG/dq by forward differences of the model's gravity (the module under test uses
    central ones), symmetrised."""
    g0 = robot.gravity(q)
    S = np.array([(robot.gravity(q + h * e) - g0) / h for e in np.eye(robot.n)]).T
    return 0.5 * (S + S.T)


def pid_gravity_share(robot, table, k_p, every=5) -> float:
    """max along the path of the largest generalized eigenvalue of (-dG/dq, K_P): the share of
    K_P that gravity takes back in its worst direction."""
    return max(float(eigh(-gravity_jacobian(robot, q), np.diag(k_p), eigvals_only=True)[-1])
               for q in np.asarray(table['q'])[::every])


def pid_rigid_pole(robot, table, k_p, k_i, k_d, every=5) -> float:
    """Largest real part of the roots of det(M s^3 + K_D s^2 + (K_P + dG/dq) s + K_I) = 0 along
    the path: the cubic matrix polynomial as a generalized eigenproblem (scipy), not M's inverse."""
    from scipy.linalg import eig
    n = robot.n
    I, Z = np.eye(n), np.zeros((n, n))
    worst = -np.inf
    for q in np.asarray(table['q'])[::every]:
        M, S = robot.mass_matrix(q), gravity_jacobian(robot, q)
        A = np.block([[Z, I, Z], [Z, Z, I], [-np.diag(k_i), -(np.diag(k_p) + S), -np.diag(k_d)]])
        B = np.block([[I, Z, Z], [Z, I, Z], [Z, Z, M]])
        worst = max(worst, float(np.max(eig(A, B, right=False).real)))
    return worst


def fastest_mode(gain, masses) -> float:
    """The largest eigenvalue of M^-1 diag(gain) along the path: eigh(K, M), not M's inverse."""
    return max(float(eigh(np.diag(gain), M, eigvals_only=True)[-1]) for M in masses)


@pytest.mark.parametrize('n', [3, 6])
def test_the_generated_arm_file_is_the_family_member(n):
    folder = ROOT / 'config' / f'generated{n}'
    robot, table = setup(folder)
    family = generated_robot(n)
    rng = np.random.default_rng(3)
    for q in rng.uniform(robot.joint_limits.lower, robot.joint_limits.upper, size=(5, n)):
        assert np.allclose(robot.mass_matrix(q), family.mass_matrix(q), rtol=1e-12, atol=1e-14)
        assert np.allclose(robot.structure_matrix(q), family.structure_matrix(q), rtol=1e-12, atol=1e-14)
    # the experiment's claim: the path (with its offset) inside the limits, under the speed limit
    q, dq = np.asarray(table['q']), np.asarray(table['dq'])
    offset = yaml.safe_load((folder / 'experiment.yaml').read_text())['trajectory']['initial_offset']
    assert np.all(q + offset <= robot.joint_limits.upper) and np.all(q >= robot.joint_limits.lower)
    assert np.all(np.abs(dq) <= robot.joint_limits.velocity)


@pytest.mark.parametrize('folder', [ROOT / 'config', GENERATED, ROOT / 'config' / 'planar2',
                                    ROOT / 'config' / 'generated6', ROOT / 'config' / 'caspr2r'])
def test_each_gain_puts_its_fastest_mode_where_its_rule_says(folder):
    robot, table = setup(folder)
    data, _, facts = derive(robot, table)
    drive = robot.drive
    # the slider-cable mode by hand: the slider's reflected mass on the cable's stiffness
    reflected = (drive.motor_inertia + drive.screw_inertia) / drive.lead ** 2 + drive.slider_mass
    omega_c = math.sqrt(robot.cables.stiffness / float(np.max(reflected)))
    assert facts.omega_c == pytest.approx(omega_c, rel=1e-12)
    masses = path_masses(robot, table)
    for gain, target in ((data['theorem1']['K_D'], THEOREM_DAMPING_MODE * omega_c),
                         (data['pid']['K_D'], PID_DAMPING_MODE * omega_c)):
        assert fastest_mode(gain, masses) == pytest.approx(target, rel=ROUNDING), gain
    # PID's K_P: its fastest mode where the rule puts it, or above it only as far as gravity's
    # share of it (pid_gravity_share, below) needs
    k_p, target = data['pid']['K_P'], (PID_STIFFNESS_MODE * omega_c) ** 2
    mode, share = fastest_mode(k_p, masses), pid_gravity_share(robot, table, k_p)
    assert mode >= target * (1 - ROUNDING) and share <= PID_GRAVITY_SHARE * (1 + ROUNDING)
    if mode > target * (1 + ROUNDING):
        assert share == pytest.approx(PID_GRAVITY_SHARE, rel=ROUNDING)
    lightest = min(float(np.linalg.eigvalsh(M)[0]) for M in masses)
    th1 = data['theorem1']
    assert th1['rho'] / th1['epsilon1'] == pytest.approx(ROBUST_MODE * omega_c * lightest, rel=ROUNDING)
    th2 = data['theorem2']
    assert th2['zeta_max'] ** 2 / th2['epsilon2'] == pytest.approx(th1['rho'] / th1['epsilon1'], rel=2 * ROUNDING)
    low = data['low_level']      # damping ratio 0.7 of the slider on its cable
    assert low['active_damping'] / (2 * math.sqrt(robot.cables.stiffness * float(np.max(reflected)))) == \
        pytest.approx(0.7, rel=ROUNDING)


@pytest.mark.parametrize('folder', [ROOT / 'config', GENERATED, ROOT / 'config' / 'planar2',
                                    ROOT / 'config' / 'generated6', ROOT / 'config' / 'caspr2r'])
def test_pid_integral_is_the_fastest_that_the_rigid_arm_takes(folder):
    """K_I / K_P: the prototype's 8 if PID on the rigid arm, linearised along the path, is stable
    with it; otherwise the first 2^-1/4 step below 8 that is -- the step above it is not."""
    robot, table = setup(folder)
    pid = derive(robot, table)[0]['pid']
    k_p, k_i, k_d = (np.array(pid[k]) for k in ('K_P', 'K_I', 'K_D'))
    steps = round(math.log(float(np.median(k_i / k_p)) / PID_INTEGRAL_RATE) / math.log(PID_INTEGRAL_STEP))
    rate = PID_INTEGRAL_RATE * PID_INTEGRAL_STEP ** steps
    assert np.allclose(k_i / k_p, rate, rtol=ROUNDING)
    assert pid_rigid_pole(robot, table, k_p, k_i, k_d) < 0.0
    if steps > 0:          # the step above, with two digits as the file carries them
        above = np.array([float(f'{x:.2g}') for x in rate / PID_INTEGRAL_STEP * k_p])
        assert pid_rigid_pole(robot, table, k_p, above, k_d) > 0.0


@pytest.mark.parametrize('name', ['generated3', 'generated6', 'caspr2r'])
def test_the_file_parses_for_every_law_and_is_what_cdsm_gains_writes(name, tmp_path):
    folder = ROOT / 'config' / name
    robot, table = setup(folder)
    out = tmp_path / 'controllers.yaml'
    done = subprocess.run([sys.executable, '-m', 'cdsm_core.cli', 'gains', '--robot', f'config/{name}/robot.yaml',
                           '--experiment', f'config/{name}/experiment.yaml', '--out', str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert out.read_text() == (folder / 'controllers.yaml').read_text(), \
        f'config/{name}/controllers.yaml is not what `cdsm gains` writes now: write it again'
    again = subprocess.run([sys.executable, '-m', 'cdsm_core.cli', 'gains', '--out', str(out)],
                           cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert again.returncode == 1 and 'exists' in again.stderr        # nothing overwritten by surprise
    for law in registry.names(registry.HIGH) + registry.names(registry.LOW):
        registry.make(law, robot, out, registry.HIGH if law in registry.names(registry.HIGH) else registry.LOW)


def test_the_file_warns_where_one_gain_per_joint_cannot_place_the_modes():
    """The generated family's 6-link chain (config/generated6/): its modes of M^-1 W spread
    ~2900x (the module docstring's case); the 3-link arm's ~110x draws no warning."""
    six, table = setup(ROOT / 'config' / 'generated6')
    _, _, facts = derive(six, table)
    assert facts.mode_spread > MODE_SPREAD_WARNING
    assert 'WARNING' in controllers_yaml(six, table)
    robot, table3 = setup(GENERATED)
    assert 'WARNING' not in controllers_yaml(robot, table3)


@pytest.mark.parametrize('law', registry.names(registry.HIGH, comparison_only=True))
def test_a_robot_nobody_tuned_runs_the_comparison_with_them(law, tmp_path):
    from cdsm_core.io.analysis.metrics import analyze_bag, run_problems
    from cdsm_core.sim.experiment import ExperimentFiles, ExperimentSetup, run_law
    from cdsm_core.sim.recording import write_bag
    setup_ = ExperimentSetup.load(ExperimentFiles(*(GENERATED / name for name in (
        'robot.yaml', 'experiment.yaml', 'controllers.yaml', 'plant.yaml'))))
    rec = run_law(law, setup_)
    metrics = analyze_bag(write_bag(rec, tmp_path / law), robot=setup_.robot, label=law)
    assert run_problems(metrics, require_hardware_topics=True) == []
    assert metrics.commanded >= 0.995 and metrics.samples >= 2400
    assert metrics.q_rms < 0.15          # the wave is 0.15 rad: it follows it, not just survives


def drive_to_arm(robot, folder: Path, m_r=None, every: int = 5) -> float:
    """max along the path and the path shifted by its offset of the largest generalized
    eigenvalue of (J diag(m_r) J^T, M): the drives' inertia through the cables on the arm's."""
    trajectory = load_path(folder / 'experiment.yaml', robot)
    q = np.asarray(trajectory.table(CONTROL_PERIOD)['q'])[::every]
    m_r = robot.drive.reflected_mass if m_r is None else m_r
    worst = 0.0
    for x in np.vstack([q, q + trajectory.spec.initial_offset]):
        J = robot.structure_matrix(x)
        worst = max(worst, float(eigh((J * m_r) @ J.T, robot.mass_matrix(x), eigvals_only=True)[-1]))
    return worst


def test_the_6_link_arm_drives_follow_the_caspr_arm_rules():
    """config/generated6/robot.yaml, drive: rules 1-4 (config/caspr2r/robot.yaml's), recomputed."""
    robot, _ = setup(ROOT / 'config' / 'generated6')
    drive, cables = robot.drive, robot.cables
    planar = drive_to_arm(load_robot(ROOT / 'config' / 'planar2' / 'robot.yaml'), ROOT / 'config' / 'planar2')
    prototype = load_robot(ROOT / 'config' / 'robot.yaml').drive
    folder = ROOT / 'config' / 'generated6'
    ours = drive_to_arm(robot, folder)
    assert ours == pytest.approx(15.2, abs=0.1) and ours <= planar                                   # 1.
    assert drive_to_arm(robot, folder, prototype.reflected_mass[0]) == pytest.approx(52.0, abs=0.2)  # what tripped
    # the lead window the file states: rule 1 wants >= 6.6 mm, rule 2 <= 8.0 mm
    lam = drive_to_arm(robot, folder, 1.0)
    rotor = float(drive.motor_inertia[0] + drive.screw_inertia[0])
    shortest = 2 * math.pi * math.sqrt(rotor / (planar / lam - float(drive.slider_mass[0])))
    longest = 2 * math.pi * float(drive.torque_limit[0]) / (2.0 * cables.tension_max)
    assert shortest == pytest.approx(6.6e-3, abs=0.05e-3) and longest == pytest.approx(8.0e-3, abs=0.05e-3)
    assert shortest <= 2 * math.pi * float(drive.lead[0]) <= longest                                 # 1., 2.
    omega = math.sqrt(cables.stiffness / float(drive.reflected_mass[0]))                             # 4.
    assert omega == pytest.approx(math.sqrt(5.0e4 / float(prototype.reflected_mass[0])), rel=0.01)


@pytest.mark.parametrize('name', ['caspr2r', 'generated6'])
def test_robots_with_drives_sized_for_them_run_every_law_with_their_shipped_gains(name, tmp_path):
    """The CASPR 2R arm and the generated 6-link arm, which nobody tuned, with drives sized by
    config/caspr2r/robot.yaml's rules and their shipped `cdsm gains` output: the paper's
    comparison headless, no trip and every sample commanded, judged from the bags.  5 s of each
    law: with the prototype's drives the CASPR arm's laws tripped at 2.4-3.7 s, the 6-link arm's
    PID at 3.8 s (4.7 s with only the integral rule); and the arm did not fall (the CASPR arm
    reached 2.6 rad before its trip)."""
    from cdsm_core.io.analysis.metrics import analyze_bag, run_problems
    from cdsm_core.sim.experiment import ExperimentFiles, ExperimentSetup, run_law
    from cdsm_core.sim.recording import write_bag
    folder = ROOT / 'config' / name
    setup_ = ExperimentSetup.load(ExperimentFiles(*(folder / f for f in (
        'robot.yaml', 'experiment.yaml', 'controllers.yaml', 'plant.yaml'))))
    for law in registry.names(registry.HIGH, comparison_only=True):
        rec = run_law(law, setup_, duration=5.0)
        metrics = analyze_bag(write_bag(rec, tmp_path / law), robot=setup_.robot, label=law)
        assert run_problems(metrics, require_hardware_topics=True) == [], law
        assert metrics.commanded >= 0.995 and metrics.samples >= 1200, law
        a = rec.arrays()
        assert np.max(np.linalg.norm(a['q_d'] - a['q'], axis=1)) < 1.0, law


def test_a_registered_law_without_a_rule_is_named_in_the_file(monkeypatch):
    """The laws come from the registry: one registered without a starting rule here is not
    left out silently -- the file says its section must be written by hand."""
    from cdsm_core.control.registry import HIGH, LAWS, Law
    extra = Law('my_law', HIGH, 'cdsm_core.control.pd_gravity:PDGravityController', 'my_law', False)
    monkeypatch.setitem(LAWS, 'my_law', extra)
    robot, table = setup(GENERATED)
    assert '# my_law: no starting rule' in controllers_yaml(robot, table)
