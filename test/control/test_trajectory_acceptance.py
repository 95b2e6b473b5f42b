"""The trajectory acceptance (cdsm_core/control/trajectory_acceptance.py) on trajectories as the
high level receives them: tabulated as the trajectory publisher tabulates them
(cdsm_ros/trajectory_publisher.py: ``table(period)``, times rounded to the ns), serialised
to CDR here and read back by parse_trajectory_cdr.  The paper's path is accepted; a point
pushed past a limit, tensions no bounded set can give, the +3 rad ramp and a bad start are
refused naming the first offending point; the tension decision agrees with scipy's linprog
on the same J and mu; slicing changes nothing."""
import itertools
import struct
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linprog

from cdsm_core import ConfigError, load_robot
from cdsm_core.config import CONTROL_PERIOD, load_yaml
from cdsm_core.control.trajectory import load_path
from cdsm_core.control.trajectory_acceptance import TrajectoryAcceptance
from cdsm_core.model.closure import tension_margin
from cdsm_core.runtime.held_trajectory import HeldTrajectory, parse_trajectory_cdr
from cdsm_core.runtime.input_checks import Rejected

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / 'config'
START = 1_800_000_000_000_000_000       # header.stamp of every trajectory here [ns]
ARRIVAL = START - 500_000_000            # sent start_delay = 0.5 s ahead, as the publisher does


def cdr(names, times_ns, Q, DQ, DDQ, stamp=START) -> bytes:
    """A trajectory_msgs/JointTrajectory in little-endian CDR (as a raw subscription hands it over)."""
    out = bytearray(b'\x00\x01\x00\x00')

    def align(k):
        out.extend(b'\0' * (-(len(out) - 4) % k))

    def u32(value):
        align(4)
        out.extend(struct.pack('<I', value))

    def time(ns):
        align(4)
        out.extend(struct.pack('<iI', *divmod(int(ns), 1_000_000_000)))

    time(stamp)
    u32(1)
    out.extend(b'\0')                                   # frame_id ''
    u32(len(names))
    for name in names:
        text = name.encode() + b'\0'
        u32(len(text))
        out.extend(text)
    u32(len(times_ns))
    for i, t in enumerate(times_ns):
        for rows in (Q, DQ, DDQ):
            u32(len(rows[i]))
            align(8)
            out.extend(struct.pack(f'<{len(rows[i])}d', *rows[i]))
        u32(0)                                          # effort
        time(t)
    return bytes(out)


def published(robot, table, stamp=START) -> dict:
    """``table`` (t, q, dq, ddq) as the trajectory publisher sends it, parsed as the high level parses it."""
    times = [round(float(t) * 1e9) for t in table['t']]
    return parse_trajectory_cdr(cdr(robot.joint_names, times, table['q'], table['dq'], table['ddq'], stamp),
                                robot.joint_names)


def changed(parsed, key, index, joint, value) -> dict:
    out = dict(parsed)
    out[key] = parsed[key].copy()
    out[key][index, joint] = value
    return out


def sample_times(t_first: float, t_end: float, period=CONTROL_PERIOD) -> np.ndarray:
    """Where the acceptance samples (its module docstring): the first point, every period half
    a period after it up to the end, and the end."""
    mids = np.arange(t_first + period / 2, t_end - 1e-12, period)
    return np.concatenate([[t_first], mids, [t_end]])


def tension_for_box(J, box) -> float:
    """The largest, over the corners c of the torque box, of the least max_i |d_i| with J d = c
    (an LP each): how far inside the bounds tensions must be for the whole box to stay producible."""
    n, m = J.shape
    A = np.vstack([np.hstack([np.eye(m), -np.ones((m, 1))]), np.hstack([-np.eye(m), -np.ones((m, 1))])])
    return max(linprog(np.r_[np.zeros(m), 1.0], A_ub=A, b_ub=np.zeros(2 * m), A_eq=np.hstack([J, np.zeros((n, 1))]),
                       b_eq=corner, bounds=[(None, None)] * (m + 1), method='highs').fun
               for corner in itertools.product(*[(-b, b) for b in box]))


def refusal(acceptance, parsed, arrival=ARRIVAL, **kwargs) -> Rejected:
    with pytest.raises(Rejected) as info:
        acceptance.check(parsed, arrival, **kwargs)
    return info.value


@pytest.fixture(scope='module')
def robot():
    return load_robot(CONFIG / 'robot.yaml')


@pytest.fixture(scope='module')
def acceptance(robot):
    return TrajectoryAcceptance.from_config(robot, load_yaml(CONFIG / 'controllers.yaml'),
                                            CONFIG / 'controllers.yaml', law='theorem1')


@pytest.fixture(scope='module')
def paper(robot):
    """The paper's path tabulated every 4 ms: 2501 points, 10 s."""
    table = load_path(CONFIG / 'experiment.yaml', robot).table(CONTROL_PERIOD)
    return table, published(robot, table)


def test_the_papers_path_is_accepted(acceptance, paper):
    table, parsed = paper
    assert len(parsed['time_from_start']) == 2501
    job = acceptance.start(parsed, ARRIVAL)
    assert job.advance(float('inf')) is parsed
    assert job.done and job.samples == job.evaluated == job.checked == len(sample_times(0.0, 10.0)) == 2502


def test_the_settings_the_acceptance_uses(acceptance):
    # the high level's tension distribution (controllers.yaml: tension_min 40, the robot's
    # tension_max 800) less the 100 N margin
    assert acceptance.planned == (40.0, 800.0)
    assert (acceptance.lower, acceptance.upper) == (140.0, 700.0)
    assert acceptance.settings.max_start_ahead == 10.0


def test_the_default_margin_is_the_tension_the_report_torque_box_takes(robot, acceptance, paper):
    """controllers.yaml's reason for 100 N, every 0.1 s along the path: the least tension change
    that gives each corner of `cdsm report`'s torque box (10, 5, 2) N m is at most 99 N (an LP
    per corner), and the path keeps >= 266 N inside [40, 800] N."""
    table, _ = paper
    room, keeps = [], []
    for i in range(0, len(table['t']), 25):
        q, dq, ddq = table['q'][i], table['dq'][i], table['ddq'][i]
        J = robot.structure_matrix(q, acceptance.capstan_mu)
        room.append(tension_for_box(J, (10.0, 5.0, 2.0)))
        keeps.append(tension_margin(J, robot.inverse_dynamics(q, dq, ddq), *acceptance.planned))
    assert max(room) <= 99.5 < acceptance.settings.tension_margin, max(room)
    assert min(keeps) >= 266.0, min(keeps)


@pytest.mark.parametrize('key, index, joint, value, words', [
    ('positions', 1250, 0, 1.45, 'joint_1 position 1.45 rad above its upper limit 1.4 rad'),
    ('positions', 300, 1, -1.41, 'joint_2 position -1.41 rad below its lower limit -1.4 rad'),
    ('velocities', 700, 2, -0.41, 'joint_3 velocity -0.41 rad/s beyond its limit 0.4 rad/s'),
    ('accelerations', 2000, 1, 6.6, 'joint_2 acceleration 6.6 rad/s^2 beyond its limit 6.5 rad/s^2'),
])
def test_one_point_past_a_limit_is_refused_naming_it(acceptance, paper, key, index, joint, value, words):
    _, parsed = paper
    error = refusal(acceptance, changed(parsed, key, index, joint, value))
    assert error.reason == 'limit'
    assert str(error) == f'points[{index}] (time_from_start {index * 0.004:.3f} s): {words}', str(error)


def test_between_points_the_samples_are_what_the_high_level_evaluates(robot, acceptance):
    """Two points just inside joint 1's upper limit, leaving it at +0.3 rad/s and coming back:
    HeldTrajectory.at bends above the limit between them; the sample that does is named."""
    upper = robot.joint_limits.upper[0]
    q = np.array([[upper - 0.001, -1.0, -1.0], [upper - 0.001, -1.0, -1.0]])
    dq = np.array([[0.3, 0.0, 0.0], [-0.3, 0.0, 0.0]])
    parsed = parse_trajectory_cdr(cdr(robot.joint_names, [0, 40_000_000], q, dq, np.zeros((2, 3))),
                                  robot.joint_names)
    held = HeldTrajectory()
    held.load(parsed)
    times = sample_times(0.0, 0.04)
    over = [k for k, t in enumerate(times) if held.at(START + round(t * 1e9))[2][0] > upper]
    assert over, 'the interpolation should bend past the limit'
    error = refusal(acceptance, parsed)
    assert error.reason == 'limit'
    value = held.at(START + round(times[over[0]] * 1e9))[2][0]
    assert str(error) == (f'time_from_start {times[over[0]]:.3f} s (between points[0] and points[1]; '
                          f'sample {over[0]} at the 4 ms control period): joint_1 position {value:.6g} rad '
                          f'above its upper limit 1.4 rad'), str(error)


def test_the_ramp_to_three_radians_is_refused_at_its_first_offending_point(robot, acceptance, paper):
    """The trajectory that drove a cable to 1059 N: from the path's start to +3 rad on every
    joint over 10 s."""
    table, _ = paper
    q0, t = table['q'][0], table['t']
    rate = (3.0 - q0) / t[-1]
    ramp = {'t': t, 'q': q0 + np.outer(t, rate), 'dq': np.tile(rate, (len(t), 1)), 'ddq': np.zeros((len(t), 3))}
    limits = robot.joint_limits
    outside = ((ramp['q'] > limits.upper) | (ramp['q'] < limits.lower) | (np.abs(ramp['dq']) > limits.velocity))
    first = int(np.flatnonzero(outside.any(axis=1))[0])
    error = refusal(acceptance, published(robot, ramp))
    assert error.reason == 'limit'
    assert str(error).startswith(f'points[{first}] '), str(error)


@pytest.fixture(scope='module')
def infeasible(robot, acceptance):
    """Accelerations within the limits that no bounded tensions can give: every sign pattern of
    the acceleration limits at a pose just inside the stretched-out corner of the joint range,
    judged by the closure LP; the worst one."""
    limits = robot.joint_limits
    q = np.array([limits.lower[0] + 0.01, limits.upper[1] - 0.01, limits.upper[2] - 0.01])
    J = robot.structure_matrix(q, acceptance.capstan_mu)
    best = min((tension_margin(J, robot.inverse_dynamics(q, np.zeros(3), np.array(s) * limits.acceleration),
                               *acceptance.planned), s) for s in itertools.product((-1.0, 1.0), repeat=3))
    assert best[0] < 0.0, best       # infeasible even without the margin
    return q, np.array(best[1]) * limits.acceleration


def test_tensions_no_bounded_set_can_give_are_refused_naming_the_point(robot, acceptance, infeasible):
    """At rest for 0.5 s (feasible), then that acceleration for 8 ms (a consistent trajectory:
    q, q', q'' of a constant acceleration, inside every limit)."""
    table = accelerating_after_a_hold(*infeasible)
    t = table['t']
    parsed = published(robot, table)
    # the first sample the closure LP finds short of the margin, evaluated as the high level will
    held = HeldTrajectory()
    held.load(parsed)
    times = sample_times(0.0, t[-1])
    for first, time in enumerate(times):
        _, _, qs, dqs, ddqs = held.at(START + round(time * 1e9))
        if tension_margin(robot.structure_matrix(qs, acceptance.capstan_mu), robot.inverse_dynamics(qs, dqs, ddqs),
                          *acceptance.planned) < 100.0:
            break
    k = int(np.searchsorted(t, time)) - 1
    assert 0.49 < time < 0.51
    error = refusal(acceptance, parsed)
    assert error.reason == 'infeasible'
    assert str(error).startswith(f'time_from_start {time:.3f} s (between points[{k}] and points[{k + 1}]; '
                                 f'sample {first} at the 4 ms control period): no input tensions within '
                                 f'[140, 700] N'), str(error)
    assert 'at the upper bound 700 N' in str(error) or 'at the lower bound 140 N' in str(error)


def test_the_tension_decision_agrees_with_linprog_on_the_same_J_and_mu(robot, acceptance):
    """Random samples inside the limits (a two-point trajectory: the first point is the sample,
    the end a hold), kept where the closure LP's margin is clearly above or below the 100 N
    margin: the acceptance decides as the LP does.  Half of them drawn near the stretched-out
    corner of the range, decelerating every joint (where the margin runs out)."""
    limits = robot.joint_limits
    rng = np.random.default_rng(17)
    h = 0.001
    corner = np.array([limits.lower[0], limits.upper[1], limits.upper[2]])
    verdicts = {True: 0, False: 0}
    for draw in range(400):
        if draw % 2:
            q = rng.uniform(limits.lower + 0.02, limits.upper - 0.02)
            ddq = rng.uniform(-1.0, 1.0, 3) * limits.acceleration
        else:
            q = np.clip(corner + rng.uniform(-0.3, 0.3, 3), limits.lower + 0.02, limits.upper - 0.02)
            ddq = -rng.uniform(0.3, 1.0, 3) * limits.acceleration
        dq = rng.uniform(-0.8, 0.8, 3) * limits.velocity
        J = robot.structure_matrix(q, acceptance.capstan_mu)
        margin = tension_margin(J, robot.inverse_dynamics(q, dq, ddq), *acceptance.planned)
        if abs(margin - 100.0) < 2.0 or margin > 250.0:
            continue
        expected = margin >= 100.0
        if verdicts[expected] >= 12:
            continue
        points = {'t': np.array([0.0, h]), 'q': np.array([q, q + dq * h + 0.5 * ddq * h * h]),
                  'dq': np.array([dq, dq + ddq * h]), 'ddq': np.array([ddq, ddq])}
        parsed = published(robot, points)
        try:
            acceptance.check(parsed, ARRIVAL)
            accepted = True
        except Rejected as error:
            assert error.reason == 'infeasible' and str(error).startswith('points[0] '), str(error)
            accepted = False
        assert accepted == expected, (q, dq, ddq, margin)
        verdicts[expected] += 1
        if min(verdicts.values()) >= 12:
            break
    assert min(verdicts.values()) >= 12, verdicts


def test_a_time_that_does_not_increase_is_refused_by_the_parser(robot, paper):
    table, _ = paper
    times = [round(float(t) * 1e9) for t in table['t']]
    times[1000] = times[999]
    with pytest.raises(Rejected) as info:
        parse_trajectory_cdr(cdr(robot.joint_names, times, table['q'], table['dq'], table['ddq']), robot.joint_names)
    assert info.value.reason == 'stamp'


def test_the_start_time_rule(acceptance, paper):
    _, parsed = paper                   # 10 s long
    assert acceptance.check(parsed, START - 10_000_000_000) is parsed          # 10 s ahead: the most allowed
    error = refusal(acceptance, parsed, START - 10_001_000_000)
    assert error.reason == 'stamp' and 'after it arrived, more than max_start_ahead = 10 s' in str(error)
    assert acceptance.check(parsed, START + 9_990_000_000) is parsed           # started, 10 ms left: the node joins
    for late in (10_000_000_000, 12_000_000_000):                               # nothing left to run
        error = refusal(acceptance, parsed, START + late)
        assert error.reason == 'stamp' and 'the whole trajectory lies in the past' in str(error)


def accelerating_after_a_hold(q, a, hold=125):
    """At rest at q for hold samples, then the constant acceleration a for 8 ms."""
    t = np.arange(hold + 3) * CONTROL_PERIOD
    moving = np.clip(t - t[hold], 0.0, None)[:, None]
    return {'t': t, 'q': q + 0.5 * a * moving ** 2, 'dq': a * moving, 'ddq': np.where(t[:, None] >= t[hold], a, 0.0)}


def test_slices_give_the_verdict_of_one_call(robot, acceptance, paper, infeasible):
    """The paper's path; a point past a limit; a position jump of 10 mrad at points[2400]
    (inside the limits: the sample on the way there is too fast); tensions running out at 0.5 s."""
    table, parsed = paper
    point_limit = changed(parsed, 'accelerations', 2400, 2, -41.0)
    sample_limit = changed(parsed, 'positions', 2400, 0, parsed['positions'][2400, 0] + 0.01)
    late_infeasible = published(robot, accelerating_after_a_hold(*infeasible))
    verdicts = {}
    for name, case in (('path', parsed), ('point', point_limit), ('sample', sample_limit),
                       ('tensions', late_infeasible)):
        outcomes = []
        for budget in (float('inf'), 1e-3, 0.0):
            job = acceptance.start(case, ARRIVAL)
            try:
                while (verdict := job.advance(budget)) is None:
                    pass
                outcomes.append(('accepted', verdict is case))
            except Rejected as error:
                outcomes.append((error.reason, str(error)))
                with pytest.raises(Rejected):               # and again on a later call
                    job.advance(1.0)
            if budget == 0.0:                               # one sample's work a slice at most
                assert job.slices >= job.evaluated
        assert outcomes[0] == outcomes[1] == outcomes[2], outcomes
        verdicts[name] = outcomes[0]
    assert verdicts['path'] == ('accepted', True)
    assert verdicts['point'][0] == 'limit' and verdicts['point'][1].startswith('points[2400] ')
    assert verdicts['sample'][0] == 'limit' and 'between points[2399] and points[2400]' in verdicts['sample'][1]
    assert verdicts['tensions'][0] == 'infeasible'


def test_a_chunk_is_checked_joined_to_what_is_held(robot, acceptance, paper):
    table, parsed = paper
    half = 1250
    first = {key: (value[:half] if key != 'stamp' else value) for key, value in parsed.items()}
    second = {key: (value[half:] if key != 'stamp' else value) for key, value in parsed.items()}
    held = HeldTrajectory()
    held.load(first)
    job = acceptance.start(second, ARRIVAL, held=held)
    assert job.advance(float('inf')) is second
    assert job.samples == len(sample_times(first['time_from_start'][-1], 10.0))   # from the held end on
    # a chunk whose first point jumps 20 mrad from the held end: the way between them is too fast
    jumped = changed(second, 'positions', 0, 0, second['positions'][0, 0] + 0.02)
    error = refusal(acceptance, jumped, held=held)
    assert error.reason == 'limit'
    assert "(between the held trajectory's last point and points[0]; sample" in str(error), str(error)


def test_the_planar_arm_takes_its_own_path(paper):
    robot = load_robot(CONFIG / 'planar2' / 'robot.yaml')
    acceptance = TrajectoryAcceptance.from_config(robot, load_yaml(CONFIG / 'planar2' / 'controllers.yaml'),
                                                  CONFIG / 'planar2' / 'controllers.yaml', law='theorem1')
    table = load_path(CONFIG / 'planar2' / 'experiment.yaml', robot).table(CONTROL_PERIOD)
    parsed = published(robot, table)
    assert acceptance.check(parsed, ARRIVAL) is parsed
    # its controllers.yaml's reason for 30 N, every 0.1 s: experiment.yaml's torque box (2, 1) N m
    # takes at most 29 N of tension change, and the path keeps >= 154 N inside [40, 500] N
    assert acceptance.settings.tension_margin == 30.0 and acceptance.planned == (40.0, 500.0)
    room, keeps = [], []
    for i in range(0, len(table['t']), 25):
        q, dq, ddq = table['q'][i], table['dq'][i], table['ddq'][i]
        J = robot.structure_matrix(q, acceptance.capstan_mu)
        room.append(tension_for_box(J, (2.0, 1.0)))
        keeps.append(tension_margin(J, robot.inverse_dynamics(q, dq, ddq), *acceptance.planned))
    assert max(room) <= 29.5 and min(keeps) >= 154.0, (max(room), min(keeps))


def test_a_bad_section_names_file_and_field(robot, tmp_path):
    data = load_yaml(CONFIG / 'controllers.yaml')
    for section, field in (({'tension_margin': 400.0}, 'trajectory_acceptance.tension_margin'),
                           ({'tension_margin': -1.0}, 'trajectory_acceptance.tension_margin'),
                           ({'max_start_ahead': 0.0}, 'trajectory_acceptance.max_start_ahead'),
                           ({'margin': 10.0}, 'trajectory_acceptance.margin')):
        with pytest.raises(ConfigError) as info:
            TrajectoryAcceptance.from_config(robot, {**data, 'trajectory_acceptance': section}, 'controllers.yaml')
        assert info.value.field == field and 'controllers.yaml' in str(info.value)
