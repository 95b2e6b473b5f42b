"""A short text report of a robot model: sizes, parameters, identifiability, closure."""
from __future__ import annotations

import numpy as np

from cdsm_core.model.closure import path_closure


#: the prototype's torque box [N m] (test/model/test_closure.py gives its reasons); another
#: robot's experiment file gives its own as closure.torque_box (cdsm_core/cli.py)
PROTOTYPE_CLOSURE_BOX = (10.0, 5.0, 2.0)


def model_report(robot, trajectory=None, box=PROTOTYPE_CLOSURE_BOX) -> str:
    lines = [f'robot {robot.name}: n = {robot.n} joints, m = {robot.m} cables, '
             f'{robot.cables.n_points} attachment points, {robot.cables.n_segments} segments',
             f'capstan mu = {robot.cables.mu}, tensions in [{robot.cables.tension_min:g}, '
             f'{robot.cables.tension_max:g}] N, reflected slider mass '
             f'{robot.drive.reflected_mass[0]:.1f} kg',
             '', 'parameter vector pi (A5):']
    for name, value in zip(robot.parameter_names(), robot.parameters()):
        lines.append(f'  {name:10s} {value: .6f}')
    ident = robot.identifiability()
    lines.append(f'stacked regressor rank {ident["rank"]} of {ident["n_parameters"]}: '
                 f'{ident["n_parameters"] - ident["rank"]} combinations are not identifiable:')
    for column in ident['null_space'].T:
        terms = [f'{c:+.3f} {n}' for c, n in zip(column, ident['names']) if abs(c) > 1e-3]
        lines.append('  ' + ' '.join(terms))
    if trajectory is not None:
        if len(box) != robot.n:
            raise ValueError(f'closure torque box {list(box)} has {len(box)} entries, the robot has '
                             f'n = {robot.n} joints (the default is the prototype\'s; pass one per joint)')
        closure = path_closure(robot, trajectory.table(0.05), box)
        lines.append(f'force closure along the experiment path (torque box +-{list(box)} N m): '
                     f'min tension margin {closure["min_margin"]:.1f} N at t = {closure["worst_time"]:.2f} s')
        q = trajectory.q0
        J = robot.structure_matrix(q)
        lines.append(f'J(q_d(0)) =\n{np.array2string(J, precision=4, suppress_small=True)}')
    return '\n'.join(lines)
