"""`cdsm` command line: report | gains | sim | analyze | run | recover.

`run` drives the ROS graph; it starts processes (cdsm_ros.bringup) and never
imports ROS here, so cdsm_core stays ROS-free.  The commands on the running graph
(GRAPH_COMMANDS) run in cdsm_ros.ctl, a process of their own.  The ``cdsm`` console
script enters at cdsm_ros.ctl:console, which serves ``estop`` and ``reset`` itself
before importing anything heavy (this package's ``__init__`` loads the robot model)
and hands every other command to :func:`main`.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

from cdsm_core.config import ConfigError, config_file
from cdsm_core.control import registry


#: commands on the running graph (cdsm_ros/ctl.py): its local control socket and standard services
GRAPH_COMMANDS = {'estop': "latch the drives' e-stop (local control socket, else the ROS service)",
                  'reset': "leave the drives' latched state (local control socket, else the ROS service)",
                  'status': 'lifecycle states, diagnostics, live rate, last trip',
                  'param': 'get or set a node parameter', 'lifecycle': "a managed node's lifecycle state"}


def config_dir() -> Path:
    """The folder of the default configs (cdsm_core.config.config_file)."""
    return config_file('robot.yaml').parent


def closure_box(experiment_path, n: int) -> tuple[float, ...] | None:
    """The experiment file's ``closure.torque_box`` (n half widths [N m]), None when absent."""
    from cdsm_core.config import Fields, load_yaml, parse
    from cdsm_core.model.closure import ClosureSettings
    root = Fields(load_yaml(experiment_path), experiment_path)
    if not root.has('closure'):
        return None
    return tuple(parse(ClosureSettings, root.section('closure'), {'n': n}).torque_box.tolist())


def _report(args) -> int:
    from cdsm_core import load_robot
    from cdsm_core.model.report import PROTOTYPE_CLOSURE_BOX, model_report
    from cdsm_core.control.trajectory import load_path
    robot = load_robot(args.robot)
    trajectory = load_path(args.experiment, robot)
    box = closure_box(args.experiment, robot.n)
    if box is None:
        box = PROTOTYPE_CLOSURE_BOX
        if len(box) != robot.n:
            raise ConfigError('closure.torque_box', f'missing: the force-closure check needs one torque '
                              f'half width per joint (n = {robot.n}); the default {list(box)} N m is '
                              f'the prototype\'s', args.experiment)
    print(model_report(robot, trajectory, box))
    return 0


def _gains(args) -> int:
    from cdsm_core import load_robot
    from cdsm_core.config import CONTROL_PERIOD
    from cdsm_core.control.starting_gains import controllers_yaml
    from cdsm_core.control.trajectory import load_path
    robot = load_robot(args.robot)
    table = load_path(args.experiment, robot).table(CONTROL_PERIOD)
    text = controllers_yaml(robot, table, f'{args.robot}, path of {args.experiment}')
    if args.out == '-':
        print(text)
        return 0
    out = Path(args.out)
    if out.exists() and not args.force:
        print(f'cdsm gains: {out} exists (--force overwrites it)', file=sys.stderr)
        return 1
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    print(f'cdsm gains: starting gains for {robot.name} written to {out} '
          f'(cdsm sim --controllers {out} runs them)')
    return 0


def _sim(args) -> int:
    from cdsm_core.sim.experiment import sim_main
    return sim_main(args)


def _campaign(args) -> int:
    from cdsm_core.study.campaign_main import campaign_main
    return campaign_main(args)


def _recover(args) -> int:
    from cdsm_core.io.bag_format import BagError
    from cdsm_core.io.bag_recovery import recover_bag
    try:
        count = recover_bag(args.bag)
    except BagError as exc:
        print(f'cdsm recover: {exc}', file=sys.stderr)
        return 2
    print(f'{args.bag}: recovered {count} messages')
    return 0


def _analyze(argv) -> int:
    from cdsm_core.io.analysis.cli import analyze_main
    return analyze_main(argv)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == 'analyze':
        return _analyze(argv[1:])
    if argv and argv[0] == 'run':
        command = [sys.executable, '-m', 'cdsm_ros.bringup', *argv[1:]]
        return subprocess.call(command, env=os.environ.copy())
    if argv and argv[0] in GRAPH_COMMANDS:       # the running graph, over its services (ROS)
        return subprocess.call([sys.executable, '-m', 'cdsm_ros.ctl', *argv], env=os.environ.copy())
    parser = argparse.ArgumentParser(prog='cdsm', description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest='command', required=True)
    configs = config_dir()
    report = sub.add_parser('report', help='print the model report')
    report.add_argument('--robot', default=str(configs / 'robot.yaml'))
    report.add_argument('--experiment', default=str(configs / 'experiment.yaml'))
    gains = sub.add_parser('gains', help="starting gains from the robot's own model: a controllers file "
                           'with each value\'s reason (cdsm_core/control/starting_gains.py)')
    gains.add_argument('--robot', default=str(configs / 'robot.yaml'))
    gains.add_argument('--experiment', default=str(configs / 'experiment.yaml'),
                       help='the path the gains are derived along (inertias, regressor, gravity)')
    gains.add_argument('--out', required=True, help="the controllers file to write ('-': print it)")
    gains.add_argument('--force', action='store_true', help='overwrite --out if it exists')
    sim = sub.add_parser('sim', help='run the experiment headless, one bag per law')
    sim.add_argument('--law', default='all', choices=registry.names(registry.HIGH) + ('all',),
                     help="high-level law (all: the paper's comparison, "
                     f"{', '.join(registry.names(registry.HIGH, comparison_only=True))})")
    sim.add_argument('--out', default='runs/sim')
    sim.add_argument('--robot', default=str(configs / 'robot.yaml'))
    sim.add_argument('--experiment', default=str(configs / 'experiment.yaml'))
    sim.add_argument('--controllers', default=str(configs / 'controllers.yaml'))
    sim.add_argument('--plant', default=str(configs / 'plant.yaml'))
    sim.add_argument('--seed', type=int, default=None, help='plant seed (default: config)')
    sim.add_argument('--duration', type=float, default=None, help='seconds (default: the trajectory)')
    sim.add_argument('--figures', action='store_true', help='also write the figures')
    sim.add_argument('--hardware-backend', default=None, metavar='PACKAGE.MODULE:CLASS',
                     help="the drives behind this hardware backend (the hardware node's parameter), a "
                          'simulation of its own, e.g. cdsm_core.fieldbus.simulated_bus:SimulatedBusBackend '
                          '(default: the plant in this process)')
    sim.add_argument('--hardware-config', default='', help="the backend's own settings file (its hardware_config)")
    from cdsm_core.study.campaign_main import add_parser as add_campaign_parser
    add_campaign_parser(sub, lambda name: configs / name)
    recover = sub.add_parser('recover', help='rebuild a bag whose recorder was killed (SIGKILL)')
    recover.add_argument('bag')
    sub.add_parser('analyze', help='metrics and figures of bags: cdsm analyze BAG... [--out DIR]')
    sub.add_parser('run', help='run the experiment through the ROS 2 graph (see cdsm run --help)')
    for name, what in GRAPH_COMMANDS.items():
        sub.add_parser(name, help=f'{what} (the running graph; see cdsm {name} --help)')
    args = parser.parse_args(argv)
    try:
        return {'report': _report, 'gains': _gains, 'sim': _sim, 'recover': _recover, 'campaign': _campaign}[args.command](args)
    except ConfigError as exc:
        print(f'cdsm: configuration error: {exc}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
