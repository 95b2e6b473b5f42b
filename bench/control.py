"""Controller timing: median microseconds per call (run: PYTHONPATH=. .venv/bin/python bench/control.py).

Rows: each high-level law's full update at n = 3 (checks, law, J(q), tension QP, rate),
the tension distribution alone, the low-level update, and the high-level cycle
(Theorem 1) on generated_robot(n) for n = 3, 6, 12, 24 (target < 1 ms at 24).
Every call is timed on its own; the median over many calls is reported (the VM
stalls now and then, so means mislead).  ``--repeat`` sets the calls per row.

To add plant-step or sim-time/wall-time rows, append (label, callable) pairs in
:func:`extra_cases` - the section marked for it - and they are timed and printed
with the rest.
"""
from __future__ import annotations

import argparse
import copy
import statistics
import time
from pathlib import Path

import numpy as np

from cdsm_core import generated_robot, load_robot
from cdsm_core.control import registry
from cdsm_core.control.interface import CableSample, JointReference, JointSample, TensionSetpoint
from cdsm_core.control.trajectory import load_path

CONFIG = 'config/controllers.yaml'
CONFIG_DIR = Path(__file__).resolve().parents[1] / 'config'


def median_us(fn, repeat: int, warmup: int = 50) -> float:
    for _ in range(warmup):
        fn()
    samples = []
    clock = time.perf_counter_ns
    for _ in range(repeat):
        start = clock()
        fn()
        samples.append(clock() - start)
    return statistics.median(samples) / 1e3


def high_level_case(law: str, robot, gains: dict, states):
    """A callable running one update per call, cycling through precomputed (q, dq, q_d, dq_d, ddq_d)."""
    ctrl = registry.make(law, robot, None, registry.HIGH, section=gains)
    ctrl.reset(0.0, JointSample(states[0][0], states[0][1]))
    counter = [0]
    inputs = [(JointSample(q, dq), JointReference(q_d, dq_d, ddq_d)) for q, dq, q_d, dq_d, ddq_d in states]

    def call():
        k = counter[0] % len(states)
        counter[0] += 1
        ctrl.update(k * 0.004, 0.004, *inputs[k])
    return call


def prototype_states(robot, count: int = 250):
    traj = load_path('config/experiment.yaml', robot)
    rng = np.random.default_rng(0)
    states = []
    for t in np.linspace(0.0, traj.duration, count):
        q_d, dq_d, ddq_d = traj.sample(t)
        noise = rng.normal(scale=0.01, size=robot.n)
        states.append((q_d + noise, dq_d + noise, q_d, dq_d, ddq_d))
    return states


def generated_states(robot, count: int = 100):
    """Small motions about the straight (force-closed) configuration."""
    rng = np.random.default_rng(1)
    states = []
    for k in range(count):
        s = 0.05 * np.sin(0.1 * k + np.arange(robot.n))
        states.append((s + rng.normal(scale=0.005, size=robot.n), 0.1 * np.cos(0.1 * k + np.arange(robot.n)),
                       s, 0.1 * np.cos(0.1 * k + np.arange(robot.n)), np.zeros(robot.n)))
    return states


def scalar_theorem1_gains(gains: dict) -> dict:
    """Theorem 1's configured gains collapsed to scalars so they fit any n (timing only)."""
    scaled = copy.deepcopy(gains)
    for key in ('Lambda', 'K_D', 'K_pi'):
        scaled[key] = float(np.median(np.asarray(scaled[key], float)))
    scaled['tension_distribution'] = {}   # the generated family has its own tension bounds
    return scaled


def core_cases(repeat: int):
    robot = load_robot('config/robot.yaml')
    states = prototype_states(robot)
    cases = []
    for law in registry.names(registry.HIGH):
        cases.append((f'high level {law} update (n=3, m=6)',
                      high_level_case(law, robot, registry.load_section(CONFIG, law), states)))

    ctrl = registry.make('theorem1', robot, CONFIG)
    problems = []
    for q, dq, q_d, dq_d, ddq_d in states:
        problems.append((robot.structure_matrix(q), robot.inverse_dynamics(q_d, dq_d, ddq_d)))
    counter = [0]

    def tension_call():
        J, mu = problems[counter[0] % len(problems)]
        counter[0] += 1
        ctrl.tension.solve(J, mu)
    cases.append(('tension distribution solve (m=6)', tension_call))
    # a new q every call: J reuses the kinematics of a repeated q
    configurations = [state[0] for state in states]
    turn = [0]

    def next_q():
        turn[0] += 1
        return configurations[turn[0] % len(configurations)]
    cases.append(('  for reference: structure_matrix J(q)', lambda: robot.structure_matrix(next_q())))
    cases.append(('  for reference: regressor Phi', lambda: robot.regressor(*(next_q(),) * 4)))

    low = registry.make('theorem3', robot, CONFIG, registry.LOW)
    rng = np.random.default_rng(2)
    tau0 = 100.0 + rng.normal(size=robot.m)
    zeros = np.zeros(robot.m)
    low.reset(0.0, CableSample(tau0, zeros))
    measured = CableSample(tau0, zeros, zeros)
    setpoint = TensionSetpoint(np.full(robot.m, 101.0), zeros)
    cases.append(('low level update (m=6)',
                  lambda: low.update(0.0, 0.004, measured, setpoint)))

    base = scalar_theorem1_gains(registry.load_section(CONFIG, 'theorem1'))
    for n in (3, 6, 12, 24):
        generated = generated_robot(n)
        cases.append((f'high level theorem1 cycle, generated n={n} (m={2 * n})',
                      high_level_case('theorem1', generated, base, generated_states(generated))))
    return cases


# ---------------------------------------------------------------------- plant and whole runs
def extra_cases(repeat: int):
    """The plant step (4 ms of simulated hardware) at the experiment's start state."""
    from cdsm_core.config import load_yaml
    from cdsm_core.sim.plant import Plant
    from cdsm_core.control.trajectory import load_path

    robot = load_robot(CONFIG_DIR / 'robot.yaml')
    trajectory = load_path(CONFIG_DIR / 'experiment.yaml', robot)
    plant = Plant.from_config(load_yaml(CONFIG_DIR / 'robot.yaml'), load_yaml(CONFIG_DIR / 'plant.yaml'))
    plant.reset(trajectory.q0 + 0.15)
    hold = plant.holding_torque.copy()

    def step():
        plant.step(hold, 0.004)
        plant.measure()
    return [('plant step + measure (4 ms, n=3)', step)]


def whole_runs(runs: int = 5) -> list[tuple[str, float, float]]:
    """Headless experiment (10 s simulated) per law: median wall time and sim/wall ratio."""
    from cdsm_core.sim import experiment

    files = experiment.ExperimentFiles(CONFIG_DIR / 'robot.yaml', CONFIG_DIR / 'experiment.yaml',
                                       CONFIG_DIR / 'controllers.yaml', CONFIG_DIR / 'plant.yaml')
    reference = experiment.reference_table(files)
    rows = []
    for law in experiment.LAWS:
        walls, simulated = [], 0.0
        for _ in range(runs):
            rec = experiment.run_law(law, files, reference=reference)
            walls.append(rec.wall_time)
            simulated = rec.t[-1]
        wall = float(np.median(walls))
        rows.append((law, wall, simulated / wall))
    return rows


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=3000, help='timed calls per row')
    args = parser.parse_args(argv)
    # Whole runs first, in a fresh process: after the micro-benchmarks below have built
    # the n = 24 arm and cycled thousands of states, the same runs measure ~15 % slower.
    whole = whole_runs()
    rows = core_cases(args.repeat) + extra_cases(args.repeat)
    width = max(len(label) for label, _ in rows)
    print(f'{"case":<{width}}  median [us]')
    for label, fn in rows:
        print(f'{label:<{width}}  {median_us(fn, args.repeat):10.1f}')
    print('\nheadless experiment, 10 s simulated (median of 5 runs; planning the reference and writing the bag excluded)')
    print(f'{"law":<10s} {"wall [s]":>9s} {"sim/wall":>9s}')
    for law, wall, ratio in whole:
        print(f'{law:<10s} {wall:9.2f} {ratio:8.1f}x')


if __name__ == '__main__':
    main()
