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
"""
from __future__ import annotations

import os
import sys
import time

MANAGED = ('hardware_node', 'low_level_controller', 'high_level_controller')
NODES = ('trajectory_publisher', *MANAGED, 'robot_state_node', 'recorder')
SILENT = {'recorder'}            # publishes no /diagnostics
TRANSITIONS = ('configure', 'activate', 'deactivate', 'cleanup', 'shutdown')


class Ctl:
    """One short-lived client node (its name unique per process)."""

    def __init__(self):
        import rclpy
        from .spin import init_rclpy
        os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        init_rclpy()
        self.rclpy = rclpy
        self.node = rclpy.create_node(f'cdsm_ctl_{os.getpid()}')

    def close(self) -> None:
        self.node.destroy_node()
        if self.rclpy.ok():
            self.rclpy.shutdown()

    def call(self, srv_type, name: str, request, timeout: float, quiet: bool = False):
        """The service's response, or None (with a message on stderr unless ``quiet``) when
        it is not there or does not answer in ``timeout`` seconds."""
        client = self.node.create_client(srv_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                if not quiet:
                    print(f'cdsm: service {name} not available (is the node running, in this '
                          f'ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}?)', file=sys.stderr)
                return None
            future = client.call_async(request)
            self.rclpy.spin_until_future_complete(self.node, future, timeout_sec=timeout)
            if not future.done():
                print(f'cdsm: {name}: no answer within {timeout:.0f} s', file=sys.stderr)
                return None
            return future.result()
        finally:
            self.node.destroy_client(client)

    # ------------------------------------------------------------------ lifecycle
    def lifecycle_state(self, node: str, timeout: float = 10.0, quiet: bool = False) -> str | None:
        from lifecycle_msgs.srv import GetState
        response = self.call(GetState, f'/{node}/get_state', GetState.Request(), timeout, quiet)
        return None if response is None else response.current_state.label

    def change_state(self, node: str, transition: str, timeout: float = 30.0) -> bool:
        from lifecycle_msgs.srv import ChangeState
        request = ChangeState.Request()
        request.transition.label = transition
        response = self.call(ChangeState, f'/{node}/change_state', request, timeout)
        return bool(response is not None and response.success)

    # ------------------------------------------------------------------ parameters
    def get_parameter(self, node: str, name: str, timeout: float = 5.0):
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python
        response = self.call(GetParameters, f'/{node}/get_parameters', GetParameters.Request(names=[name]),
                             timeout)
        if response is None or not response.values or response.values[0].type == 0:
            return None, response is not None
        return parameter_value_to_python(response.values[0]), True

    def set_parameter(self, node: str, name: str, value, timeout: float = 5.0) -> tuple[bool, str]:
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter
        current, reachable = self.get_parameter(node, name, timeout)
        if not reachable:
            return False, f'node /{node} not reachable'
        if current is None:
            return False, f'/{node} has no parameter {name!r}'
        value = _like(value, current)
        request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        response = self.call(SetParameters, f'/{node}/set_parameters', request, timeout)
        if response is None:
            return False, f'/{node}: no answer'
        result = response.results[0]
        return bool(result.successful), result.reason

    # ------------------------------------------------------------------ status
    def status(self, seconds: float, timeout: float) -> tuple[list[dict], list[str]]:
        """Rows per node (lifecycle state, its /diagnostics) and one for joint_states, and
        the running nodes that did not report within ``timeout``.

        Listens until every running cdsm node has reported and joint_states has been heard
        for ``seconds``, at most ``timeout`` from the start.  Beside a SCHED_FIFO graph on 2
        cores this process (normal scheduler) is starved: discovering the graph alone has
        taken 2-8 s here, so the wait is for what has been heard, not a fixed window.  The
        rate is the publisher's, from the samples' stamps (one tick apart; the median step,
        so samples this starved reader dropped do not count against the graph); the rate
        heard here is reported beside it."""
        from diagnostic_msgs.msg import DiagnosticArray
        from sensor_msgs.msg import JointState
        from .qos import qos_profiles
        qos = qos_profiles()
        statuses: dict[str, object] = {}
        samples: list[tuple[int, int]] = []     # (stamp ns, receive ns)
        self.node.create_subscription(DiagnosticArray, '/diagnostics',
                                      lambda msg: statuses.update({s.name: s for s in msg.status}),
                                      qos['status_sub'])
        self.node.create_subscription(
            JointState, '/joint_states',
            lambda msg: samples.append((msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec,
                                        time.monotonic_ns())), qos['control_sub'])

        def status_of(node):
            return next((s for name, s in statuses.items() if name.rstrip('/').split('/')[-1] == node
                         or name.split(':')[0].strip('/') == node), None)

        def reporting(names: set) -> set:
            return names & set(NODES) - SILENT        # the running nodes that publish /diagnostics

        give_up = time.monotonic() + timeout
        while time.monotonic() < give_up:
            self.rclpy.spin_once(self.node, timeout_sec=0.05)
            heard_long_enough = bool(samples) and time.monotonic_ns() - samples[0][1] >= seconds * 1e9
            nodes = reporting(set(self.node.get_node_names()))
            if heard_long_enough and nodes and all(status_of(node) is not None for node in nodes):
                break
        present = set(self.node.get_node_names())
        silent = sorted(node for node in reporting(present) if status_of(node) is None)
        rows = []
        for node in NODES:
            status = status_of(node)
            if node in MANAGED:
                state = self.lifecycle_state(node, 3.0, quiet=True)
            else:
                state = '-' if node in present else None
            row = {'node': node, 'lifecycle': state or 'not running'}
            if status is not None:
                values = {kv.key: kv.value for kv in status.values}
                row.update(level=int.from_bytes(status.level, 'little') if isinstance(status.level, bytes)
                           else int(status.level), message=status.message, values=values)
            rows.append(row)
        rows.append({'node': 'joint_states', **sample_rates(samples)})
        return rows, silent


def sample_rates(samples: list[tuple[int, int]]) -> dict:
    """joint_states' rate from (stamp ns, receive ns) pairs: ``rate_hz`` the publisher's (1 /
    the median step between the stamps of consecutive samples heard), ``heard_hz`` what
    arrived here per second, over ``heard_s`` seconds."""
    if len(samples) < 3:
        return {'rate_hz': 0.0, 'heard_hz': 0.0, 'heard_s': 0.0, 'samples': len(samples)}
    stamps = sorted(stamp for stamp, _ in samples)
    steps = sorted(b - a for a, b in zip(stamps, stamps[1:]) if b > a)
    received = [rx for _, rx in samples]
    span = (received[-1] - received[0]) * 1e-9
    return {'rate_hz': 1e9 / steps[len(steps) // 2] if steps else 0.0,
            'heard_hz': (len(samples) - 1) / span if span > 0 else 0.0, 'heard_s': span,
            'samples': len(samples)}


def _like(value, current):
    """``value`` as the current parameter's type where YAML read it as another: 1 -> 1.0 for
    a double, [20, 4, 0.3] -> floats for a double array."""
    if isinstance(current, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if isinstance(current, (list, tuple)) and current and isinstance(current[0], float) and isinstance(value, list):
        return [float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in value]
    return value


def _parse_value(text: str):
    import yaml
    from cdsm_core.config import _Loader
    return yaml.load(text, Loader=_Loader)


def local_control():
    """cdsm_core.runtime.local_control (standard library only), loaded from its file when the
    cdsm_core package is not imported yet: importing it as usual runs the package's
    ``__init__``, which loads the robot model (numpy, pinocchio, numba: ~1.3 s here).  Kept
    in sys.modules under its own name, so a later import of the package finds this one."""
    name = 'cdsm_core.runtime.local_control'
    if name in sys.modules:
        return sys.modules[name]
    import importlib
    if 'cdsm_core' in sys.modules:
        return importlib.import_module(name)
    import importlib.util
    from pathlib import Path
    package = importlib.util.find_spec('cdsm_core')
    path = Path(next(iter(package.submodule_search_locations))) / 'runtime' / 'local_control.py'
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


#: cdsm estop / reset run at this SCHED_FIFO priority where allowed: above every normal
#: process, below every real-time node of the graph (cdsm_ros/bringup_parameters.py PRIORITIES: the
#: lowest, the recorder, at 40), so they never delay a tick
CLIENT_PRIORITY = 1


def above_normal_processes() -> bool:
    """This short-lived process on SCHED_FIFO :data:`CLIENT_PRIORITY` (with reset-on-fork: a
    child starts on the normal scheduler), if it may (root or CAP_SYS_NICE): a loaded machine
    otherwise leaves it only what the graph's SCHED_FIFO nodes and every other process leave
    (bench/estop.py).  The interpreter's start before this call stays on the normal scheduler
    (`chrt -f 1 cdsm estop` covers that too)."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO | os.SCHED_RESET_ON_FORK, os.sched_param(CLIENT_PRIORITY))
        return True
    except (AttributeError, OSError):
        return False


#: set (with _ROS_WHEELS_BOOTSTRAP_COMPLETE=1) by a wrapper that starts `cdsm` without the ROS
#: wheels' re-execution of the interpreter (ros_wheels_bootstrapper.pth: it sets LD_LIBRARY_PATH
#: for the ROS libraries and execs again, ~50 ms of every start): the local path needs no ROS
#: library; anything that does re-executes itself first, with the bootstrap (:func:`with_ros`)
SKIPPED_BOOTSTRAP = 'CDSM_SKIPPED_BOOTSTRAP'


def with_ros(argv: list[str], **extra_env) -> None:
    """Return if this process started with the ROS wheels' bootstrap; else exec ``cdsm ARGV``
    again with it (never returns): rclpy, and every process `cdsm run` starts, need the
    library path it sets."""
    if os.environ.get(SKIPPED_BOOTSTRAP) != '1':
        return
    env = {k: v for k, v in os.environ.items() if k not in (SKIPPED_BOOTSTRAP, '_ROS_WHEELS_BOOTSTRAP_COMPLETE')}
    env.update(extra_env)
    sys.stdout.flush()
    sys.stderr.flush()
    os.execve(sys.executable, [sys.executable, '-c', 'import sys; from cdsm_ros.ctl import console; '
                               'sys.exit(console())', *argv], env)


def drive_command(command: str, node: str = 'hardware_node', service_only: bool = False,
                  timeout: float = 10.0) -> int:
    """``cdsm estop`` / ``cdsm reset``: the local control socket first, else the ROS service
    (waiting up to ``timeout`` for it to be discovered).  Prints what was done, the drives'
    state and the path taken; 0 done, 1 refused or no hardware node reached."""
    above_normal_processes()
    lc = local_control()
    why = os.environ.pop('CDSM_LOCAL_CONTROL', 'not tried (--service)')
    if not service_only:
        name = lc.socket_name('/' + node)
        try:
            reply = lc.request(command, '/' + node, timeout=2.0)
        except lc.LocalControlUnavailable as exc:
            why = exc.strerror or str(exc)
            print(f'cdsm {command}: local control: {why}; trying the ROS service /{node}/{command}',
                  file=sys.stderr, flush=True)
        else:
            print(f'{command}: {reply.text} [{reply.result}; via the local control socket @{name}]')
            return 0 if reply.ok else 1
    with_ros([command, '--service', '--node', node, '--timeout', str(timeout)], CDSM_LOCAL_CONTROL=why)
    from std_srvs.srv import Trigger
    ctl = Ctl()
    try:
        response = ctl.call(Trigger, f'/{node}/{command}', Trigger.Request(), timeout, quiet=True)
    finally:
        ctl.close()
    if response is None:
        print(f'cdsm {command}: no hardware node reached: local control: {why}; ROS service /{node}/{command}: '
              f'not available or no answer within {timeout:g} s (is the node running, in this '
              f'ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}?)', file=sys.stderr)
        return 1
    print(f'{command}: {response.message} [{"ok" if response.success else "refused"}; via the ROS service '
          f'/{node}/{command}]')
    return 0 if response.success else 1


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
