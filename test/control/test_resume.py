"""The high level's hold and resume (cdsm_core.control.resume): the clock, the freeze, the re-entry."""
import numpy as np
import pytest

from cdsm_core.control.resume import (HELD, HOLD, PARKED, REENTRY, HoldResume, ResumeSettings, quintic,
                                      quintic_at)
from cdsm_core.runtime.drive_supervisor import STATE_CODES

PERIOD = 4_000_000
RUNNING, ESTOP, WAITING = STATE_CODES['running'], STATE_CODES['estop'], STATE_CODES['waiting']


def ramp(trajectory_ns):
    """A trajectory moving every joint at 0.2 rad/s from 0 (t in s): q = 0.2 t."""
    if trajectory_ns < 0:
        return None
    t = trajectory_ns * 1e-9
    return 1, t, np.full(3, 0.2 * t), np.full(3, 0.2), np.zeros(3)


def test_quintic_meets_its_end_conditions_by_finite_differences():
    q0, q1, v1, a1, T = np.array([0.1, -0.3]), np.array([0.5, 0.2]), np.array([0.2, -0.1]), np.array([0.05, 0.3]), 1.7
    c = quintic(q0, q1, v1, a1, T)
    q, dq, ddq = quintic_at(c, 0.0)
    assert np.allclose(q, q0) and np.allclose(dq, 0) and np.allclose(ddq, 0)
    q, dq, ddq = quintic_at(c, T)
    assert np.allclose(q, q1) and np.allclose(dq, v1) and np.allclose(ddq, a1)
    h = 1e-5
    for s in (0.3, 1.1):
        assert np.allclose(quintic_at(c, s)[1], (quintic_at(c, s + h)[0] - quintic_at(c, s - h)[0]) / (2 * h), atol=1e-8)
        assert np.allclose(quintic_at(c, s)[2], (quintic_at(c, s + h)[1] - quintic_at(c, s - h)[1]) / (2 * h), atol=1e-7)


def drive(gate, states, q_of_k=lambda k: np.full(3, 0.05)):
    out = []
    for k, state in enumerate(states):
        gate.drive_state(state)
        out.append(gate.reference(k * PERIOD, q_of_k(k), ramp))
    return out


def test_the_clock_stands_while_the_drives_hold_and_nothing_integrates():
    gate = HoldResume()
    states = [WAITING] + [RUNNING] * 99 + [ESTOP] * 250 + [WAITING] * 5 + [RUNNING] * 2000
    refs = drive(gate, states, q_of_k=lambda k: np.full(3, 0.123))
    assert refs[0].t == 0.0 and refs[0].integrate         # the start runs on the trajectory's clock
    assert refs[1].t == pytest.approx(0.004) and refs[1].integrate
    held = refs[100:355]
    assert all(r.phase == HELD and not r.integrate for r in held)
    assert len({r.t for r in held}) == 1                   # the reference clock stands still
    assert all(np.allclose(r.q_d, 0.123) and not r.dq_d.any() for r in held)   # the measured pose, at rest
    resumed = refs[355:]
    assert resumed[0].phase == REENTRY and np.allclose(resumed[0].q_d, 0.123)   # from where the arm is
    assert gate.holds == 1 and gate.resumes == 1
    # the trajectory goes on from where it stopped: t at resume = t at the hold
    assert resumed[0].t == pytest.approx(held[0].t)
    # the re-entry ends on the trajectory, continuous, within its caps
    q = np.array([r.q_d for r in resumed])
    dq = np.array([r.dq_d for r in resumed])
    ddq = np.array([r.ddq_d for r in resumed])
    joined = next(i for i, r in enumerate(resumed) if r.phase == 1)
    assert joined * PERIOD * 1e-9 == pytest.approx(gate.last_duration, abs=PERIOD * 1e-9)
    assert np.abs(np.diff(q, axis=0)).max() < 0.25 * PERIOD * 1e-9 + 1e-9        # no jump, no faster than the cap
    assert np.abs(dq).max() <= ResumeSettings().reentry_velocity + 1e-9
    assert np.abs(ddq).max() <= ResumeSettings().reentry_acceleration + 1e-9
    assert np.allclose(resumed[joined].q_d, ramp(int(resumed[joined].t * 1e9))[2], atol=1e-3)


def test_resume_hold_parks_until_a_new_trajectory():
    gate = HoldResume(ResumeSettings(resume=HOLD))
    refs = drive(gate, [RUNNING] * 50 + [ESTOP] * 10 + [RUNNING] * 100, q_of_k=lambda k: np.full(3, 0.3))
    assert all(r.phase == PARKED and np.allclose(r.q_d, 0.3) for r in refs[60:])
    gate.replaced()
    gate.drive_state(RUNNING)
    assert gate.reference(200 * PERIOD, np.full(3, 0.3), ramp).phase == REENTRY


def test_a_deactivated_node_resumes_through_a_reentry():
    gate = HoldResume()
    drive(gate, [RUNNING] * 50)
    gate.interrupt()
    gate.drive_state(RUNNING)
    assert gate.reference(60 * PERIOD, np.zeros(3), ramp).phase == HELD
    gate.restart()
    assert gate.reference(400 * PERIOD, np.zeros(3), ramp).phase == REENTRY


def test_a_reentry_stays_inside_the_joint_limits():
    upper = np.full(3, 0.06)
    gate = HoldResume(limits=(np.full(3, -1.0), upper))

    def near_limit(ns):
        return None if ns < 0 else (2, ns * 1e-9, np.full(3, 0.059), np.zeros(3), np.zeros(3))
    drive(gate, [RUNNING] * 5)
    gate.drive_state(ESTOP)
    gate.reference(6 * PERIOD, np.full(3, -0.9), near_limit)
    gate.drive_state(RUNNING)
    refs = [gate.reference(k * PERIOD, np.full(3, -0.9), near_limit) for k in range(7, 3000)]
    assert max(float(r.q_d.max()) for r in refs) <= 0.06 + 1e-12


def test_a_first_trajectory_taken_after_its_start_is_retimed_to_begin_now():
    gate = HoldResume()
    late = 300 * PERIOD                       # taken 1.2 s after its start
    gate.drive_state(RUNNING)
    first = gate.reference(late, np.zeros(3), ramp)
    assert first.t == 0.0 and np.allclose(first.q_d, 0.0)          # from its first point
    assert gate.retimed_s == pytest.approx(1.2)
    assert gate.reference(late + 10 * PERIOD, np.zeros(3), ramp).t == pytest.approx(0.04)
    assert [kind for kind, _, _ in gate.events] == ['retimed']
