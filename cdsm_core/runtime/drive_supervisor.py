"""The drives' safety logic: watchdog, stale-command hold, limits, e-stop (ROS-free).

A real driver can reuse it as is; the hardware node wraps it around the plant."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdsm_core.config import CONTROL_PERIOD, safety_setting


RUNNING, WAITING, SAFE, ESTOP, INACTIVE = 'running', 'waiting', 'safe', 'estop', 'inactive'
SLACK_REACTIONS = ('quick_stop', 'warn')
STATE_CODES = {WAITING: 0, RUNNING: 1, SAFE: 2, ESTOP: 3, INACTIVE: 4}


def drives_apply(state_code: float, guard_hold: float = 0.0) -> bool:
    """True if the drives apply the next motor command that reaches them: running, and not
    held by the command-path guard.  A low level restarts its law from the measured tensions
    on every sample until then (cdsm_core.control.low_level.DriveHoldBridge): while the drives
    wait (a restarted low level's first commands may take seconds to be delivered), hold a
    latched quick stop (safe, e-stop) or are inactive, or the guard holds them, the law would
    integrate a tension error they do not respond to and apply it as a step when they take its
    first command (a resume after an e-stop reached 1002-1089 N).

    The stale-command hold counts as applying: it ends with the next fresh command, at once.
    It lasts one stall (20 ms up to the watchdog), during which the controllers do not run,
    and the law's state from before it still fits the arm.  Restarting the law there instead
    leaves it holding the measured tension rather than the set-point (headless, a 20-90 ms
    stall at 0.2 s: a cable at -0.7 N measured and RMS ||q~|| +7 to +25 %, against at least
    34.7 N and +1 to +10 % without)."""
    return state_code == STATE_CODES[RUNNING] and guard_hold == 0.0


@dataclass(frozen=True, kw_only=True)
class SupervisorSettings:
    """The supervisor's settings: the hardware node's safety parameters (config/nodes.yaml is
    generated from them, cdsm_core/node_parameters.py) and the headless loop's drives."""

    watchdog_timeout: float = safety_setting(
        'no fresh motor command for this long after the first one -> safe state (quick stop and hold)',
        's', lo=0.008, hi=10.0, default=0.1,
        reason='like fieldbus drives: a short VM stall must not trip it')
    stale_timeout: float = safety_setting(
        'a motor command for a sample older than this at a tick is stale: hold the tension of that '
        'tick until a fresh one arrives, instead of applying it open-loop', 's', lo=CONTROL_PERIOD, hi=10.0,
        default=0.02, reason='above normal jitter (four late commands), below a stall')
    stale_damping: float = safety_setting(
        'stale-command tension hold: damping of motor-speed changes', 'N m s/rad', lo=0.0, hi=1.0,
        default=3.5e-4,
        reason='c = d/D^2 = 860 N s/m, damping ratio ~0.3 of the 5.6 Hz slider-cable mode '
               '(2 sqrt(k m_r) = 2860 N s/m); the headless stall tests measured 0 to 1e-3 alike')
    torque_limit: float = safety_setting(
        "motor torque limit; 0 = the drive's rated torque (robot_config drive.torque_limit)", 'N m',
        lo=0.0, hi=100.0, default=0.0)
    tension_limit: float = safety_setting(
        'cable tension limit: a measured tension above it -> safe state; torques clipped to D x '
        'limit; 0 = 1.25 x cables.tension_bounds.max', 'N', lo=0.0, hi=1e5, default=0.0,
        reason='1.25 x 800 N = 1000 N on the prototype')
    hold_stiffness: float = safety_setting('quick-stop hold: motor angle stiffness', 'N m/rad', lo=0.0, hi=10.0,
                                    default=0.05)
    hold_damping: float = safety_setting('quick-stop hold: motor damping', 'N m s/rad', lo=0.0, hi=1.0,
                                  default=0.005, reason='B dt / J_rotor = 1.2 < 2: a stable explicit step')
    slack_floor: float = safety_setting(
        'a measured tension below this is a slack cable', 'N', lo=0.0, hi=1e4, default=5.0,
        reason='a quarter of the prototype\'s 20 N tension_bounds.min, which keeps every cable taut over '
               'the load cells\' noise: a cable this low no longer holds the joints it pulls')
    slack_time: float = safety_setting(
        'a cable below slack_floor for this long while running is a slack-cable fault', 's',
        lo=CONTROL_PERIOD, hi=10.0, default=0.04,
        reason='ten samples: not one noisy sample, well inside a quarter of the 5.6 Hz slider-cable period '
               'that a slack cable needs to snap taut again')
    slack_reaction: str = safety_setting(
        'what a slack-cable fault does: quick_stop = the safe state (quick stop and hold, latched until '
        'reset); warn = counted and logged only', kind='string', choices=SLACK_REACTIONS, default='warn',
        reason='warn until measured on a quiet machine: quick_stop tripped graph runs on a loaded VM in the '
               'initial transient (cable_4 at 0.4 N for 40 ms while stale commands were held); no "hold '
               'the tensions" reaction is offered: it would hold the slack cable slack')

    def check_bounds(self, robot, where: str = 'safety settings') -> None:
        """These settings against what ``robot``'s config physically allows, across fields;
        :class:`~cdsm_core.config.ConfigError` naming the first field out of bounds and the bound.

        The parameter ranges alone let a tension limit of 1e5 N through; the bounds that
        matter come from the robot config:

        * ``tension_limit`` (as :meth:`limits` takes it: 0 = the default): above the planning
          maximum ``cables.tension_bounds.max`` (at or below it, a tension the planner asks
          for trips the drives) and at most ``cables.breaking_load`` / BREAKING_LOAD_FACTOR
          (the trip acts on a *measured* tension: a cable must survive the overshoot of the
          quick stop above it);
        * ``torque_limit`` (0 = the rated torque): at most the drive's rated torque
          ``drive.torque_limit`` and at least ``drive.lead`` x ``tension_bounds.max``, what
          the planning maximum tension needs (below it the supervisor clips what the
          controllers command within their own bounds);
        * ``stale_timeout`` below ``watchdog_timeout``: the stale-command hold bridges a stall
          shorter than the watchdog, which then takes over (at or above it there is none)."""
        from cdsm_core.config import ConfigError
        torque, tension = self.limits(robot)
        cables, drive = robot.cables, robot.drive
        planning = cables.tension_max
        if tension <= planning:
            raise ConfigError('tension_limit', f'{tension:g} N is not above the planning maximum '
                              f'cables.tension_bounds.max = {planning:g} N: the drives would trip on a tension '
                              'the controllers are allowed to ask for', where)
        if cables.breaking_load is None:
            raise ConfigError('tension_limit', 'the robot config states no cables.breaking_load to check it '
                              'against', where)
        ceiling = cables.breaking_load / BREAKING_LOAD_FACTOR
        if tension > ceiling:
            raise ConfigError('tension_limit', f'{tension:g} N is above cables.breaking_load / '
                              f'{BREAKING_LOAD_FACTOR:g} = {cables.breaking_load:g} / {BREAKING_LOAD_FACTOR:g} '
                              f'= {ceiling:g} N (the safety factor against breaking a cable)', where)
        rated = np.broadcast_to(np.asarray(drive.torque_limit, float), torque.shape)
        needed = np.broadcast_to(np.asarray(drive.lead, float) * planning, torque.shape)
        over = np.flatnonzero(torque > rated)
        if over.size:
            k = int(over[0])
            raise ConfigError('torque_limit', f'{torque[k]:g} N m is above the drive\'s rated torque '
                              f'drive.torque_limit = {rated[k]:g} N m (motor_{k + 1})', where)
        under = np.flatnonzero(torque < needed)
        if under.size:
            k = int(under[0])
            raise ConfigError('torque_limit', f'{torque[k]:g} N m is below drive.lead x '
                              f'cables.tension_bounds.max = {needed[k]:.4g} N m (motor_{k + 1}), what the '
                              'planning maximum tension needs', where)
        if self.stale_timeout >= self.watchdog_timeout:
            raise ConfigError('stale_timeout', f'{self.stale_timeout:g} s is not below watchdog_timeout = '
                              f'{self.watchdog_timeout:g} s: the stale-command hold bridges a stall shorter '
                              'than the watchdog', where)

    def limits(self, robot) -> tuple[np.ndarray, float]:
        """(torque limit per motor [N m], tension limit [N]) with the 0 = default rules applied."""
        drive = robot.drive
        torque = (np.asarray(drive.torque_limit, float) if self.torque_limit == 0.0
                  else np.full(robot.m, self.torque_limit))
        return torque, self.tension_limit or TENSION_LIMIT_FACTOR * robot.cables.tension_max

    def apply(self, supervisor: 'Supervisor', robot) -> None:
        """These settings on a running supervisor (its state and hold stay), checked first
        (:meth:`check_bounds`: ConfigError, and nothing changed, when out of bounds).  The
        drives' own limits go with them (the hardware node: the backend's ``set_limits``)."""
        self.check_bounds(robot)
        torque, tension_limit = self.limits(robot)
        supervisor.watchdog_ns = int(self.watchdog_timeout * 1e9)
        supervisor.stale_ns = int(self.stale_timeout * 1e9)
        supervisor.stale_damping = float(self.stale_damping)
        supervisor.torque_limit = np.asarray(torque, float)
        supervisor.tension_limit = float(tension_limit)
        supervisor.upper = np.minimum(supervisor.torque_limit, supervisor.lead * supervisor.tension_limit)
        supervisor.hold_stiffness, supervisor.hold_damping = self.hold_stiffness, self.hold_damping
        supervisor.set_slack(self.slack_floor, self.slack_time, self.slack_reaction, robot.cable_names)

    def supervisor(self, robot, motor_position, tension) -> 'Supervisor':
        """The supervisor of ``robot``'s drives, holding ``motor_position`` at ``tension`` until
        the first command."""
        torque, tension_limit = self.limits(robot)
        supervisor = Supervisor(self.watchdog_timeout, torque, tension_limit, robot.drive.lead,
                                self.hold_stiffness, self.hold_damping, motor_position, tension,
                                self.stale_timeout, self.stale_damping)
        supervisor.set_slack(self.slack_floor, self.slack_time, self.slack_reaction, robot.cable_names)
        return supervisor


TENSION_LIMIT_FACTOR = 1.25   # the default tension trip: 1.25 x cables.tension_max
#: the tension trip is at most cables.breaking_load / this (SupervisorSettings.check_bounds)
BREAKING_LOAD_FACTOR = 2.0


class Supervisor:
    """The hardware's drive supervisor: watchdog, limits, e-stop.

    States: ``waiting`` (from start, and after a reset) -> ``running`` on the first valid
    motor command; ``running`` -> ``safe`` when no fresh command arrived for longer than
    ``watchdog_timeout`` (counted on the drive's own ticks, so a stall of the whole machine
    that also stops the drive loop is not taken for a lost controller -- up to about the
    watchdog's own length: after a longer one the drives have gone that long without a
    command, and trip as a real drive's watchdog would; measured with the graph stopped
    whole: 60-92 ms bridged every time, 116-152 ms tripped 3 times of 4) or a measured
    tension exceeds ``tension_limit``; any state -> ``estop`` on the e-stop service.
    ``safe`` and ``estop`` latch until the reset service; commands are ignored meanwhile.
    ``inactive`` is the managed node's deactivate (cdsm_ros/managed.py): the same quick-stop
    hold, asked for, not a trip (no trip counted, nothing latched); activate goes back to
    ``waiting``.

    Outside ``running`` the drives *quick-stop and hold* (``hold_torque``): each motor holds
    its angle where the hold began, with the static torque of the tension it had then, so
    the sliders stand still and the elastic cables keep the arm where it was, taut.  While
    waiting at start this is the static balance of the initial pose.  Every torque is then
    clipped to +-torque_limit and, upwards, to D tension_limit.

    *Stale commands* (a machine stall shorter than the watchdog): a command is for the sample
    whose stamp it carries and is applied over the following period.  When, at a tick, the
    newest command is for a sample more than ``stale_timeout`` old (default 20 ms: up to four late
    commands -- ordinary jitter -- are bridged by holding the last torque, a stall is not),
    the drives *hold the tension*: each applies the static torque of the tension measured
    at that tick, D tau0, damped against any change of its motor speed since then,
    - ``stale_damping`` (theta_m' - theta_m'(hold)) -- not latched, not a trip -- until a
    command for a sample younger than ``stale_timeout`` arrives; then they resume it at once.
    Neither alternative works: the last torque held open-loop rings the 5-6 Hz slider-cable
    mode without the low level's active damping (it tripped a Theorem 1 run at 20-45 ms of
    late commands), and locking the motor angles (the quick-stop hold) while the arm still
    swings from the initial offset (~1 rad/s) slackens a cable within 20 ms.  Holding the
    tensions keeps the joint torques of the moment, the arm moves on as it was and every
    cable stays taut; the watchdog bounds it (after ``watchdog_timeout`` the latched quick
    stop takes over, which holds position).  ``stale_events`` / ``stale_ticks`` count it."""

    def __init__(self, watchdog_timeout: float, torque_limit, tension_limit: float, lead,
                 hold_stiffness: float, hold_damping: float, motor_position, tension,
                 stale_timeout: float = 0.020, stale_damping: float = 3.5e-4):
        self.watchdog_ns = int(watchdog_timeout * 1e9)
        self.stale_ns = int(stale_timeout * 1e9)
        self.stale_damping = float(stale_damping)
        self.command_stamp_ns = None
        self.stale = False
        self.stale_hold = None
        self.stale_events = 0
        self.stale_ticks = 0
        self.torque_limit = np.asarray(torque_limit, float)
        self.tension_limit = float(tension_limit)
        self.lead = np.asarray(lead, float)
        self.upper = np.minimum(self.torque_limit, self.lead * self.tension_limit)
        self.hold_stiffness = hold_stiffness
        self.hold_damping = hold_damping
        self.state = WAITING
        self.reason = 'waiting for the first motor command (holding the initial pose)'
        self.command = None
        self.command_tick_ns = None
        self.hold = (np.array(motor_position, float), np.array(tension, float))
        self.trips = 0
        self.torque_clipped = 0
        # the command-path guard's hold (a second publisher on the command topic): the tension
        # hold while it lasts, the watchdog paused, nothing latched (cdsm_ros/command_guard.py)
        self.guard_hold = False
        self.guard_ticks = 0
        # slack cables (set_slack): a tension below the floor for slack_ns while running
        self.slack_floor, self.slack_ns, self.slack_reaction = 0.0, 0, 'warn'
        self.cable_names: tuple = ()
        self.slack_since: dict[int, int] = {}    # cable index -> tick it went below the floor
        self.slack_events = 0
        self.slack_reason = ''

    def set_slack(self, floor: float, duration: float, reaction: str, cable_names=()) -> None:
        """The slack-cable fault: a measured tension below ``floor`` [N] for ``duration`` [s]
        while running -> ``reaction`` (SLACK_REACTIONS).  0 N floor: off."""
        if reaction not in SLACK_REACTIONS:
            raise ValueError(f'slack reaction must be one of {SLACK_REACTIONS}, got {reaction!r}')
        self.slack_floor, self.slack_ns, self.slack_reaction = float(floor), int(duration * 1e9), reaction
        self.cable_names = tuple(cable_names)

    def _slack(self, tick_ns: int, tension, motor_position) -> None:
        """Count (and react to) cables below the floor for longer than slack_ns (running only:
        in a hold the drives already stand still)."""
        values = np.asarray(tension, float).tolist()
        if min(values) >= self.slack_floor:
            self.slack_since.clear()
            return
        for k, value in enumerate(values):
            if value >= self.slack_floor:
                self.slack_since.pop(k, None)
                continue
            since = self.slack_since.setdefault(k, tick_ns)
            if tick_ns - since >= self.slack_ns and since >= 0:
                name = self.cable_names[k] if k < len(self.cable_names) else f'cable_{k + 1}'
                self.slack_events += 1
                self.slack_since[k] = -1          # counted once until it is taut again
                self.slack_reason = (f'slack cable {name}: {value:.1f} N, below {self.slack_floor:g} N for '
                                     f'{(tick_ns - since) * 1e-6:.0f} ms')
                if self.slack_reaction == 'quick_stop':
                    self.trip(SAFE, self.slack_reason, motor_position, tension)

    def command_received(self, tau_m: np.ndarray, tick_ns: int, stamp_ns: int | None = None) -> bool:
        """A validated command for the sample stamped ``stamp_ns`` (None: the current tick's);
        False if ignored (safe or e-stop latched, or inactive)."""
        if self.state in (SAFE, ESTOP, INACTIVE):
            return False
        self.command = tau_m
        self.command_tick_ns = tick_ns
        self.command_stamp_ns = tick_ns if stamp_ns is None else stamp_ns
        if self.state == WAITING:
            self.state, self.reason = RUNNING, 'commanded'
        return True

    def trip(self, state: str, reason: str, motor_position, tension) -> None:
        if self.state == state or (self.state == ESTOP and state == SAFE):
            return
        if self.state == RUNNING:  # hold where the motion stopped
            self.hold = (np.array(motor_position, float), np.array(tension, float))
        self.trips += 1
        self.state, self.reason = state, reason
        self.slack_since.clear()

    def deactivate(self, motor_position, tension) -> None:
        """The quick-stop hold, asked for (not a trip): where the drives are now."""
        if self.state in (SAFE, ESTOP, INACTIVE):
            return                        # already holding (a latched trip stays latched)
        self.hold = (np.array(motor_position, float), np.array(tension, float))
        self.state, self.reason = INACTIVE, 'deactivated: quick stop and hold'
        self.stale = False

    def activate(self) -> None:
        """From ``inactive`` back to ``waiting`` (holding until a fresh command)."""
        if self.state == INACTIVE:
            self.state, self.reason = WAITING, 'activated: holding, waiting for a fresh motor command'
            self.command = self.command_tick_ns = self.command_stamp_ns = None

    def reset(self) -> tuple[bool, str]:
        if self.state not in (SAFE, ESTOP):
            return False, f'nothing to reset (state {self.state})'
        previous = self.reason
        self.state, self.reason = WAITING, 'reset: holding, waiting for a fresh motor command'
        self.command = self.command_tick_ns = self.command_stamp_ns = None
        self.stale = False
        return True, f'reset from {previous!r}; holding until a fresh motor command'

    def torque(self, tick_ns: int, motor_position, motor_velocity, tension) -> np.ndarray:
        """Motor torques to apply from this tick on."""
        if self.state == RUNNING:
            # max of the list: the same value as np.max at a fraction of its per-call cost
            # (this runs every tick)
            if max(np.asarray(tension, float).tolist()) > self.tension_limit:
                self.trip(SAFE, f'tension {np.max(tension):.1f} N over the limit '
                                f'{self.tension_limit:.1f} N', motor_position, tension)
            elif tick_ns - self.command_tick_ns > self.watchdog_ns:
                self.trip(SAFE, f'watchdog: no motor command for '
                                f'{(tick_ns - self.command_tick_ns) * 1e-6:.0f} ms',
                          motor_position, tension)
            elif self.slack_floor > 0.0:
                self._slack(tick_ns, tension, motor_position)
        if self.state == RUNNING and self.guard_hold:
            if not self.stale:               # hold the tensions of this moment, as a stale hold
                self.stale = True
                self.stale_hold = (np.array(motor_velocity, float), np.array(tension, float))
            self.guard_ticks += 1
            self.command_tick_ns = tick_ns   # the watchdog waits for the guard
            raw = self.tension_hold_torque(motor_velocity)
        elif self.state == RUNNING:
            if tick_ns - self.command_stamp_ns > self.stale_ns:
                if not self.stale:           # hold from here, where the stall found the arm
                    self.stale, self.stale_events = True, self.stale_events + 1
                    self.stale_hold = (np.array(motor_velocity, float), np.array(tension, float))
                self.stale_ticks += 1
                raw = self.tension_hold_torque(motor_velocity)
            else:
                self.stale = False
                raw = self.command
        else:
            raw = self.hold_torque(motor_position, motor_velocity)
        # np.minimum/np.maximum: np.clip's result at a fraction of its per-call cost
        limited = np.minimum(np.maximum(raw, -self.torque_limit), self.upper)
        self.torque_clipped += int((limited != raw).any())
        return limited

    def tension_hold_torque(self, motor_velocity) -> np.ndarray:
        """The stale-command hold: the static torque of the tension at its start, damped
        against changes of motor speed since then."""
        velocity, tension = self.stale_hold
        return self.lead * tension - self.stale_damping * (np.asarray(motor_velocity) - velocity)

    def hold_torque(self, motor_position, motor_velocity, hold=None) -> np.ndarray:
        """The quick-stop hold: the motor angle where it began, with that moment's tension."""
        angle, tension = self.hold if hold is None else hold
        return (self.lead * tension + self.hold_stiffness * (angle - np.asarray(motor_position))
                - self.hold_damping * np.asarray(motor_velocity))
