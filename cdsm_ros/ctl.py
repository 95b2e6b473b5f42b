"""`cdsm estop | reset | status | param | lifecycle`: the running graph from a shell, for
users without the `ros2` CLI (pip-only installs):

* ``cdsm estop`` / ``cdsm reset``: first the hardware node's local control socket
  (cdsm_core/runtime/local_control.py: same machine, same user, no DDS discovery, answered
  within a tick or two), else std_srvs/Trigger ``/hardware_node/estop`` / ``~/reset`` (a new
  DDS participant must discover the graph first: seconds beside the SCHED_FIFO graph on 2
  cores); the line printed says which path was taken, and the drives' state after the
  command.  ``--service`` takes the ROS service only.  Exit 0 done, 1 refused or no hardware
  node reached;
* ``cdsm status``: each node's lifecycle state (lifecycle_msgs GetState), its /diagnostics
  (level, message, the drives' state and last trip reason) and the rate of joint_states by
  its stamps; it waits (``--timeout``) until every running node has reported, and exits 1
  naming any that did not;
* ``cdsm param get NODE NAME`` / ``cdsm param set NODE NAME VALUE``: rcl_interfaces
  GetParameters / SetParameters (VALUE in YAML, as ``ros2 param set`` reads it: ``0.2``,
  ``[20.0, 4.0, 0.3]``, ``true``); a refused value prints the node's reason and exits 1;
* ``cdsm lifecycle NODE [get|configure|activate|deactivate|cleanup|shutdown]``: lifecycle_msgs
  ChangeState by transition label; a transition the node's state does not allow is refused
  (exit 1).

Each runs in the ROS domain and discovery range of its environment (ROS_DOMAIN_ID,
ROS_AUTOMATIC_DISCOVERY_RANGE; unset range: LOCALHOST, as ``cdsm run`` uses).

The ``cdsm`` console script enters at :func:`console`: ``estop`` and ``reset`` are served
here before anything heavy is imported (no rclpy, numpy or cdsm_core package: the package's
``__init__`` loads the robot model, ~1.3 s of imports), every other command goes to
cdsm_core.cli.

Here: the console's entry and the command line; the client node in ctl_client.py, the
drives' estop / reset in ctl_drives.py.
"""
from __future__ import annotations

import sys

from .ctl_client import MANAGED, Ctl
from .ctl_drives import drive_command, with_ros

TRANSITIONS = ('configure', 'activate', 'deactivate', 'cleanup', 'shutdown')


def _parse_value(text: str):
    import yaml
    from cdsm_core.config import _Loader
    return yaml.load(text, Loader=_Loader)


def _drive_arguments(argv: list[str]):
    """``estop|reset [--service] [--node NAME] [--timeout S]`` read without argparse (whose
    import is a noticeable part of the start-up), or None for anything else (help, a typo:
    argparse then says it)."""
    options = {'service': False, 'node': 'hardware_node', 'timeout': 10.0}
    rest = list(argv[1:])
    try:
        while rest:
            word = rest.pop(0)
            if word == '--service':
                options['service'] = True
            elif word in ('--node', '--timeout') and rest:
                options[word[2:]] = rest.pop(0) if word == '--node' else float(rest.pop(0))
            elif word.startswith(('--node=', '--timeout=')):
                key, value = word[2:].split('=', 1)
                options[key] = value if key == 'node' else float(value)
            else:
                return None
    except ValueError:
        return None
    return options


def console(argv=None) -> int:
    """The ``cdsm`` console script: ``estop`` / ``reset`` here, at once; the rest in cdsm_core.cli."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in ('estop', 'reset'):
        options = _drive_arguments(argv)
        if options is not None:
            return drive_command(argv[0], options['node'].strip('/'), options['service'], options['timeout'])
    with_ros(argv)
    if argv and argv[0] in ('estop', 'reset'):
        return main(argv)
    from cdsm_core.cli import main as cli_main
    return cli_main(argv)


def main(argv=None) -> int:
    import argparse
    parser = argparse.ArgumentParser(prog='cdsm', description='the running graph: its local control socket '
                                     'and its standard services')
    sub = parser.add_subparsers(dest='command', required=True)
    for name, what in (('estop', 'latch the drives in the e-stop (quick stop and hold)'),
                       ('reset', "leave the drives' latched state: they then hold, waiting for a fresh command")):
        command = sub.add_parser(name, help=f'{what}: the hardware node\'s local control socket, else its '
                                            f'~/{name} service')
        command.add_argument('--service', action='store_true', help='the ROS service only')
        command.add_argument('--node', default='hardware_node', help='the hardware node (fully qualified '
                             'name without the leading /)')
        command.add_argument('--timeout', type=float, default=10.0,
                             help='longest to wait for the ROS service to be discovered and answer [s]')
    status = sub.add_parser('status', help='lifecycle states, diagnostics, live rate, last trip')
    status.add_argument('--seconds', type=float, default=2.0,
                        help='how long to hear joint_states for its rate [s]')
    status.add_argument('--timeout', type=float, default=30.0,
                        help='longest to wait for the graph to be discovered and every running node '
                             'to report [s] (a shell beside the SCHED_FIFO graph is starved: seconds)')
    param = sub.add_parser('param', help='get or set a node parameter')
    param.add_argument('action', choices=('get', 'set'))
    param.add_argument('node')
    param.add_argument('name')
    param.add_argument('value', nargs='?', help='YAML, e.g. 0.2 or [20.0, 4.0, 0.3]')
    life = sub.add_parser('lifecycle', help='get or change a managed node\'s lifecycle state')
    life.add_argument('node', choices=MANAGED)
    life.add_argument('transition', nargs='?', default='get', choices=('get',) + TRANSITIONS)
    args = parser.parse_args(argv)
    if args.command == 'param' and args.action == 'set' and args.value is None:
        parser.error('param set needs a VALUE')
    if args.command in ('estop', 'reset'):
        return drive_command(args.command, args.node.strip('/'), args.service, args.timeout)
    ctl = Ctl()
    try:
        return _run(ctl, args)
    finally:
        ctl.close()


def _run(ctl: Ctl, args) -> int:
    if args.command == 'lifecycle':
        if args.transition == 'get':
            state = ctl.lifecycle_state(args.node)
            print(state or 'not reachable')
            return 0 if state else 1
        ok = ctl.change_state(args.node, args.transition)
        state = ctl.lifecycle_state(args.node)
        print(f'{args.node}: {args.transition} {"done" if ok else "refused"}; now {state}')
        return 0 if ok else 1
    if args.command == 'param':
        if args.action == 'get':
            value, reachable = ctl.get_parameter(args.node, args.name)
            if value is None:
                print(f'cdsm: /{args.node}: ' + (f'no parameter {args.name!r}' if reachable else 'not reachable'),
                      file=sys.stderr)
                return 1
            print(value)
            return 0
        ok, reason = ctl.set_parameter(args.node, args.name, _parse_value(args.value))
        print(f'{args.node} {args.name}: ' + ('set' if ok else f'refused: {reason}'))
        return 0 if ok else 1
    rows, silent = ctl.status(args.seconds, args.timeout)
    for row in rows:
        if row['node'] == 'joint_states':
            print(f"joint_states: {row['rate_hz']:.1f} Hz by its stamps ({row['samples']} samples heard here "
                  f"in {row['heard_s']:.1f} s: {row['heard_hz']:.1f} Hz)")
            continue
        level = {0: 'OK', 1: 'WARN', 2: 'ERROR', 3: 'STALE'}.get(row.get('level'), '-')
        line = f"{row['node']:22s} {row['lifecycle']:12s} {level:5s} {row.get('message', 'no /diagnostics')}"
        values = row.get('values', {})
        if row['node'] == 'hardware_node' and values:
            line += f" | drives {values.get('state', '?')}: {values.get('reason', '')}, trips {values.get('trips', '?')}"
        print(line)
    if silent:
        print(f"cdsm status: no /diagnostics from {', '.join(silent)} within {args.timeout:.0f} s (this shell "
              'may be starved beside the SCHED_FIFO graph: try a longer --timeout)', file=sys.stderr)
        return 1
    return 0

if __name__ == '__main__':
    sys.exit(main())