"""`cdsm estop` / `cdsm reset` (:func:`drive_command`): the hardware node's local control
socket first, loaded without the cdsm_core package (:func:`local_control`), else its ROS
service, re-executing with the ROS wheels' bootstrap first (:func:`with_ros`)."""
from __future__ import annotations

import os
import sys

from .ctl_client import Ctl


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
#: process, below every real-time node of the graph (cdsm_ros/bringup_parameters.py
#: PRIORITIES: the lowest, the recorder, at 40), so they never delay a tick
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
