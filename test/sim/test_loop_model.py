"""The headless loop models the real one: command delay, jitter, loss and controller stalls
between the controllers and the drives, with the hardware's drive supervisor in the loop;
and the controllers are gap-safe (a stall does not make them diverge)."""
from pathlib import Path

import numpy as np
import pytest
import yaml

from cdsm_core.sim import experiment, recording
from cdsm_core.config import ConfigError, load_yaml
from cdsm_core.runtime.drive_supervisor import STATE_CODES, Supervisor
from cdsm_core.control import registry
from cdsm_core.control.interface import CableSample, JointReference, JointSample, TensionSetpoint
from cdsm_core.sim.loop_model import LoopModel, Stall
from cdsm_core.sim.plant import Plant
from cdsm_core.model.robot_file import robot_from_dict
from cdsm_core.control.trajectory import load_path

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / 'config'
FILES = experiment.ExperimentFiles(CONFIG / 'robot.yaml', CONFIG / 'experiment.yaml',
                                   CONFIG / 'controllers.yaml', CONFIG / 'plant.yaml')
PERIOD_NS = 4_000_000
RUNNING = STATE_CODES['running']


@pytest.fixture(scope='module')
def reference():
    return experiment.reference_table(FILES)


def rms_error(rec):
    a = rec.arrays()
    return float(np.sqrt(np.mean(np.sum((a['q_d'] - a['q']) ** 2, axis=1))))


def hardware_parameters():
    return load_yaml(CONFIG / 'nodes.yaml')['hardware_node']['ros__parameters']


# ---------------------------------------------------------------- an explicit loop, the truth
def explicit_loop(law, reference, steps, shift, arrival=None):
    """The cascade written out: the command of sample k reaches the drives at sample
    k + shift and is held until the next sample (shift 0: the plain zero-order hold), or, with
    ``arrival`` [s] inside the period, that long after its own sample, from when it acts (the
    supervisor judging it on the period's sample); the low level restarting its law on every
    sample the drives do not yet run; the drive supervisor built from the hardware node's
    parameters in config/nodes.yaml."""
    robot_data = load_yaml(FILES.robot)
    robot = robot_from_dict(robot_data, FILES.robot)
    trajectory = load_path(FILES.experiment, robot)
    plant = Plant.from_config(robot_data, load_yaml(FILES.plant))
    high = registry.make(law, robot, FILES.controllers, registry.HIGH)
    low = registry.make('theorem3', robot, FILES.controllers, registry.LOW)
    plant.reset(trajectory.q0 + np.asarray(trajectory.spec.initial_offset, float))
    m = plant.measure()
    hw = hardware_parameters()
    sup = Supervisor(hw['watchdog_timeout'], robot.drive.torque_limit,
                     1.25 * robot.cables.tension_max, robot.drive.lead, hw['hold_stiffness'],
                     hw['hold_damping'], m.motor_position, plant.holding_torque / robot.drive.lead,
                     hw['stale_timeout'])
    high.reset(0.0, JointSample(m.joint_position, m.joint_velocity))
    low.reset(0.0, CableSample(m.cable_tension, m.motor_velocity))
    sent = []
    out = {'q': [], 'tau0': [], 'tau_m': [], 'motor_effort': []}
    for k in range(steps):
        m = plant.measure()
        o = high.update(k * 0.004, 0.004, JointSample(m.joint_position, m.joint_velocity),
                        JointReference(reference['q'][k], reference['dq'][k], reference['ddq'][k]))
        if sup.state != 'running':      # the low level restarts its law until the drives apply it
            low.reset(k * 0.004, CableSample(m.cable_tension, m.motor_velocity))
        tau = low.update(k * 0.004, 0.004, CableSample(m.cable_tension, m.motor_velocity, robot.cable_rate(m.joint_position, m.joint_velocity)),
                         TensionSetpoint(o.tau0_d, o.dtau0_d)).tau_m
        sent.append(tau)
        if arrival is not None:
            if k < steps - 1:
                before = sup.torque((k + 1) * PERIOD_NS, m.motor_position, m.motor_velocity, m.cable_tension)
                sup.command_received(tau, k * PERIOD_NS, k * PERIOD_NS)
                after = sup.torque((k + 1) * PERIOD_NS, m.motor_position, m.motor_velocity, m.cable_tension)
                plant.step(before, 0.004, then=[(arrival, after)])
            for key, value in (('q', m.joint_position), ('tau0', m.cable_tension), ('tau_m', tau), ('motor_effort', m.motor_torque)):
                out[key].append(value)
            continue
        if k >= shift:
            sup.command_received(sent[k - shift], k * PERIOD_NS, (k - shift) * PERIOD_NS)
        out['q'].append(m.joint_position)
        out['tau0'].append(m.cable_tension)
        out['tau_m'].append(tau)
        out['motor_effort'].append(m.motor_torque)
        if k < steps - 1:
            plant.step(sup.torque((k + 1) * PERIOD_NS, m.motor_position, m.motor_velocity, m.cable_tension),
                       0.004)
    return {key: np.array(v) for key, v in out.items()}


@pytest.mark.parametrize('law', experiment.LAWS)
def test_zero_delay_is_the_plain_loop_to_the_bit(law, reference):
    rec = experiment.run_law(law, FILES, duration=1.0, reference=reference, loop=LoopModel())
    a = rec.arrays()
    truth = explicit_loop(law, reference, len(rec.t), shift=0)
    for key, value in truth.items():
        assert np.array_equal(a[key], value), key
    assert np.all(rec.drive('state')[1:] == RUNNING)


def test_a_one_period_delay_is_a_one_sample_shift(reference):
    rec = experiment.run_law('theorem1', FILES, duration=1.0, reference=reference,
                             loop=LoopModel(delay=0.004))
    a = rec.arrays()
    truth = explicit_loop('theorem1', reference, len(rec.t), shift=1)
    for key, value in truth.items():
        assert np.array_equal(a[key], value), key
    # each command is reported by the tick after the one that applies it: age 8 ms
    assert np.allclose(a['receipt_latency'], 0.004) and np.allclose(a['receipt_age'], 0.008)


def test_a_command_inside_the_period_acts_from_its_arrival(reference):
    """A 1.5 ms delay: each command drives the plant from 1.5 ms after its sample, the
    previous one before that, in one plant step per period -- bit for bit the written-out
    cascade."""
    rec = experiment.run_law('theorem2', FILES, duration=1.0, reference=reference,
                             loop=LoopModel(delay=1.5e-3))
    a = rec.arrays()
    truth = explicit_loop('theorem2', reference, len(rec.t), shift=0, arrival=1.5e-3)
    for key, value in truth.items():
        assert np.array_equal(a[key], value), key
    assert np.allclose(a['receipt_latency'], 1.5e-3) and np.allclose(a['receipt_age'], 0.004)
    assert np.all(rec.drive('state')[1:] == RUNNING)


# ---------------------------------------------------------------- the link itself
def test_latency_jitter_and_loss_are_as_configured(reference):
    loop = LoopModel(delay=1.0e-3, jitter=0.5e-3, loss=0.2, seed=7)
    rec = experiment.run_law('theorem2', FILES, duration=2.0, reference=reference, loop=loop)
    a = rec.arrays()
    latency = a['receipt_latency']
    assert latency.min() >= 1.0e-3 - 1e-9 and latency.max() <= 1.5e-3 + 1e-9
    assert abs(latency.mean() - 1.25e-3) < 0.05e-3           # uniform on [delay, delay + jitter]
    assert np.allclose(a['receipt_age'], 0.004)              # each lands within its own period
    lost = rec.commands_lost / rec.commands_sent
    in_flight = rec.commands_sent - rec.commands_lost - latency.size   # the last one, at the end
    assert in_flight in (0, 1)
    assert abs(lost - 0.2) < 4 * np.sqrt(0.2 * 0.8 / rec.commands_sent)   # binomial, 4 sigma
    # a 6 ms delay lands in the period after next: reported 8 ms after its sample
    late = experiment.run_law('theorem2', FILES, duration=0.2, reference=reference,
                              loop=LoopModel(delay=6.0e-3)).arrays()
    assert np.allclose(late['receipt_latency'], 6.0e-3) and np.allclose(late['receipt_age'], 0.008)


def test_a_stall_skips_samples_and_the_drives_hold(reference):
    loop = LoopModel(delay=1.0e-3, stalls=(Stall(0.2, 0.048),))
    rec = experiment.run_law('theorem2', FILES, duration=0.5, reference=reference, loop=loop)
    a = rec.arrays()
    t = a['t']
    skipped = ~a['controlled'].astype(bool)
    assert np.array_equal(np.round(t[skipped], 3), np.round(np.arange(0.2, 0.248, 0.004), 3))
    dt = a['high_state'][:, rec.high_state_names.index('dt')]
    assert dt[np.flatnonzero(skipped)[-1] + 1] == pytest.approx(0.052)   # resumes: dt = the gap
    stale = rec.drive('stale').astype(bool)
    # the first tick whose newest command (sample 0.196 s) is more than stale_timeout old
    assert t[np.argmax(stale)] == pytest.approx(0.220)
    assert not stale[t > 0.26].any()                            # fresh commands again
    assert rec.drive('stale_events')[-1] == 1 and rec.drive('trips')[-1] == 0


def test_after_a_watchdog_trip_the_low_level_restarts_its_law_on_every_held_sample(reference):
    """A stall longer than the watchdog (0.1 s) trips the drives into the latched quick stop;
    the controllers resume but the drives hold: as its node does, the low level restarts its
    law from the held tensions on every such sample (zeta = 0 of (59) at a first update), so
    nothing winds up against them.  A stall shorter than the watchdog is not bridged."""
    loop = LoopModel(delay=1.0e-3, stalls=(Stall(0.2, 0.2),))
    rec = experiment.run_law('theorem1', FILES, duration=0.8, reference=reference, loop=loop)
    a = rec.arrays()
    state = rec.drive('state')
    assert rec.drive('trips')[-1] == 1 and state[-1] == STATE_CODES['safe']
    assert rec.drive_holds_bridged == 1
    zeta = [rec.low_state_names.index(f'zeta.{i + 1}') for i in range(len(rec.cable_names))]
    resumed = a['controlled'].astype(bool) & (a['t'] > 0.4)
    assert resumed.sum() > 50 and np.all(a['low_state'][resumed][:, zeta] == 0.0)
    short = experiment.run_law('theorem1', FILES, duration=0.5, reference=reference,
                               loop=LoopModel(delay=1.0e-3, stalls=(Stall(0.2, 0.048),)))
    assert short.drive('stale_events')[-1] == 1 and short.drive_holds_bridged == 0


@pytest.mark.parametrize('field, value, message', [
    ('delay', -1e-3, 'plant.loop.delay'), ('jitter', 'x', 'plant.loop.jitter'),
    ('loss', 1.0, 'plant.loop.loss'), ('jitter_distribution', 'gauss', 'plant.loop.jitter_distribution'),
    ('stalls', [{'start': 0.2, 'duration': 0.0}], 'plant.loop.stalls[0].duration'),
    ('stalls', [{'start': 0.2}], 'plant.loop.stalls[0].duration'),
    ('seed', 1.5, 'plant.loop.seed'), ('delays', 1e-3, 'plant.loop.delays')])
def test_malformed_loop_config_names_the_field(field, value, message):
    cfg = load_yaml(FILES.plant)
    cfg['plant']['loop'][field] = value
    with pytest.raises(ConfigError, match=message.replace('[', r'\[').replace(']', r'\]')):
        LoopModel.from_config(cfg, FILES.plant)


def test_the_default_loop_is_the_configured_one():
    loop = LoopModel.from_config(load_yaml(FILES.plant), FILES.plant)
    section = yaml.safe_load(FILES.plant.read_text())['plant']['loop']
    assert (loop.delay, loop.jitter, loop.loss, loop.stalls) == (
        float(section['delay']), float(section['jitter']), float(section['loss']), ())


def test_headless_bag_has_the_drives_topics(reference, tmp_path):
    from rosbags.highlevel import AnyReader
    rec = experiment.run_law('pid', FILES, duration=0.1, reference=reference,
                             loop=LoopModel(delay=1.0e-3, stalls=(Stall(0.04, 0.008),)))
    bag = recording.write_bag(rec, tmp_path / 'bag')
    with AnyReader([bag]) as reader:
        msgs = {}
        for conn, _, raw in reader.messages():
            msgs.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in msgs['/joint_reference']]
    assert stamps == [k * PERIOD_NS for k in range(len(rec.t))]
    for topic in ('/joint_reference', '/tension_setpoint'):
        assert all(m.points[0].time_from_start.sec == 0 and m.points[0].time_from_start.nanosec == 0
                   for m in msgs[topic])
    assert len(msgs['/motor_command']) == len(rec.t) - 2       # two samples skipped
    state = msgs['/hardware_node/state']
    assert list(state[0].name[:2]) == ['state', 'trips'] and 'applied_torque.6' in state[0].name
    receipts = msgs['/hardware_node/command_receipts']
    assert len(receipts) == len(rec.t) and len(receipts[0].name) == 0
    counts = [len(m.name) for m in receipts]
    assert counts[1:11] == [1] * 10 and counts[11:13] == [0, 0]   # the stall at samples 10, 11
    assert list(receipts[1].name) == ['command_1']
    assert receipts[1].position[0] == pytest.approx(1.0e-3) and receipts[1].velocity[0] == pytest.approx(0.004)


# ---------------------------------------------------------------- gap-safe controllers
STALLS = (0.020, 0.048, 0.090)
STALL_RUN = 6.0          # long enough to see a divergence (it tripped at ~1 s with 50 ms dt)


@pytest.fixture(scope='module')
def stall_runs(reference):
    base = LoopModel.from_config(load_yaml(FILES.plant), FILES.plant)
    out = {}
    for law in experiment.LAWS:
        out[law, None, None] = experiment.run_law(law, FILES, duration=STALL_RUN, reference=reference,
                                                  loop=base)
        for start in (0.2, 3.0):
            for duration in STALLS:
                out[law, start, duration] = experiment.run_law(
                    law, FILES, duration=STALL_RUN, reference=reference,
                    loop=base.with_(stalls=(Stall(start, duration),)))
    return out


@pytest.mark.parametrize('start', (0.2, 3.0))
@pytest.mark.parametrize('law', experiment.LAWS)
def test_a_stall_neither_trips_nor_degrades_tracking(stall_runs, law, start):
    plain = rms_error(stall_runs[law, None, None])
    for duration in STALLS:
        rec = stall_runs[law, start, duration]
        assert np.all(rec.drive('state')[1:] == RUNNING), (duration, 'left running')
        assert rec.drive('trips')[-1] == 0
        # not worse than the run without the stall by more than 20 % (measured: <= +10.5 %)
        assert rms_error(rec) <= 1.2 * plain, (duration, rms_error(rec), plain)


@pytest.mark.parametrize('law', experiment.LAWS)
def test_a_stall_in_the_tracking_phase_keeps_every_cable_taut(stall_runs, law):
    for duration in STALLS:
        assert stall_runs[law, 3.0, duration].arrays()['tau0'].min() > 0.0, duration


def test_a_stall_in_the_initial_transient_keeps_its_tension_margin(stall_runs):
    """The arm still swings from its 0.15 rad offset (~1 rad/s at 0.2 s): the drives' tension
    hold keeps every cable as taut as in the run without the stall (within 5 N: sensor
    noise and the shifted transient).  Locking the motor angles instead slackened a cable
    within 20 ms (Theorem 1: measured tension ~0 N at 20-90 ms, PID at 48-90 ms)."""
    for law in experiment.LAWS:
        plain = stall_runs[law, None, None].arrays()['tau0'].min()
        for duration in STALLS:
            low = stall_runs[law, 0.2, duration].arrays()['tau0'].min()
            assert low > 0.0 and low >= plain - 5.0, (law, duration, low, plain)


# ---------------------------------------------------------------- a delayed, lossy loop
@pytest.mark.parametrize('law', experiment.LAWS)
def test_a_late_lossy_loop_still_tracks(law, reference):
    plain = experiment.run_law(law, FILES, reference=reference)
    rec = experiment.run_law(law, FILES, reference=reference,
                             loop=LoopModel(delay=3.0e-3, jitter=0.5e-3, loss=0.05))
    assert rec.drive('trips')[-1] == 0 and np.all(rec.drive('state')[1:] == RUNNING)
    assert rec.arrays()['tau0'].min() > 0.0
    assert abs(rms_error(rec) - rms_error(plain)) <= 0.05 * rms_error(plain)
