"""One drive cycle: the backend, the supervisor, the receipts and the counters, one tick at a time.

The hardware node (cdsm_ros/hardware_node.py) calls :meth:`DriveCycle.tick` from its
absolute-deadline loop and :meth:`DriveCycle.command` from its ``motor_command``
subscription; the headless loop (cdsm_core/sim/loop_model.py) calls the same two with the
plant backend and a modelled link between controllers and drives.  So every safety rule,
receipt and coverage count is written once, and the graph and the headless run cannot drift.

A tick for the sample stamped ``stamp_ns`` (after ros2_control's read/write seam, owned by
one loop):

1. *judge*: the supervisor decides from the previous sample what the drives do (watchdog,
   tension limit, stale-command hold, slack; cdsm_core.runtime.drive_supervisor);
2. *write*: running, the backend ``write`` s the supervisor's torque; otherwise it ``hold`` s
   (the drives' own quick stop);
3. *read*: the backend's sample for this tick (the plant backend integrates the period);
   a failed read trips the supervisor to ``safe`` and the drives hold;
4. *count*: the wired e-stop input, the sample registered as pending a command.

Commands (:meth:`DriveCycle.command`) reach the drives between ticks, each judged with the
previous tick's stamp as the node's time base.  A command for a sample that is still
pending counts as commanded, and ``in_time`` if it is for the newest sample (it arrived
before the next tick).  A simulated link may also deliver commands *inside* the period the
tick integrates (``later``): each is judged on the period's starting sample and acts from
its arrival, which only a simulated backend can do (``stage``, cdsm_core/sim/plant_backend.py).

ROS-free: the node keeps its topics, services, logging and diagnostics; the cycle reports
what happened through ``log(kind, text, level)``.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from cdsm_core.runtime.drive_supervisor import ESTOP, RUNNING, SAFE, STATE_CODES, SupervisorSettings
from cdsm_core.runtime.hardware_interface import (CommandRejected, HardwareError, Measurement, estop_input_of,
                                                  motor_names)
from cdsm_core.runtime.input_checks import Rejected

PENDING = 64     # sample stamps kept waiting for their command (0.26 s at 250 Hz)


def backend_settings(safety: SupervisorSettings, robot, robot_config, plant_config, hardware_config='',
                     seed: int | None = None) -> dict:
    """The settings a backend's ``configure`` takes (cdsm_core/runtime/hardware_interface.py):
    the files, the sensor-noise seed (None: the config's) and the supervisor's limits and hold
    gains, so the drives and the supervisor clip alike."""
    torque_limit, tension_limit = safety.limits(robot)
    return {'robot_config': str(robot_config), 'hardware_config': hardware_config,
            'plant_config': str(plant_config), 'seed': seed, 'torque_limit': torque_limit,
            'tension_limit': tension_limit, 'hold_stiffness': safety.hold_stiffness,
            'hold_damping': safety.hold_damping}


class DriveCycle:
    """The drives' cycle around one backend (see the module docstring).

    Life cycle: ``DriveCycle(backend, robot, period, settings)`` with the backend configured;
    :meth:`activate` (first: the backend's activate, holding q(0)); per tick
    :meth:`tick`; :meth:`command` for every validated motor command; :meth:`deactivate` for
    the managed node's quick-stop hold; the backend's own deactivate is the owner's."""

    def __init__(self, backend, robot, period: float, settings: SupervisorSettings,
                 log: Callable[[str, str, str], None] | None = None):
        self.backend = backend
        self.robot = robot
        self.period_ns = int(round(period * 1e9))
        self.settings = settings
        self.log = log or (lambda kind, text, level: None)
        self.estop_input = estop_input_of(backend)
        self.joints = tuple(robot.joint_names)
        self.motors = tuple(motor_names(robot))
        self.cables = tuple(robot.cable_names)
        self.supervisor = None
        self.measurement: Measurement | None = None
        self.tick_ns = 0            # stamp of the current (latest) tick
        self.sample_ns = 0          # stamp of the newest sample read
        self.hardware_estop: str | None = None   # the wired chain's reason while open
        # Coverage, counted where the drives feel it: samples read while active, samples that
        # got a command carrying their stamp (at any time), and in time (before the next tick).
        self.published = 0
        self.first_commanded: int | None = None
        self.commanded = 0
        self.in_time = 0
        self.pending: dict[int, int] = {}       # sample stamp -> index, not yet commanded
        self.latency = 0.0          # of the newest command: its arrival - its sample's stamp [s]
        self.receipts: list[tuple[int, int]] = []   # (sample stamp, arrival) since the last tick
        self.backend_errors = 0     # ticks without a sample: the backend's read failed
        self.slack_seen = 0

    # ------------------------------------------------------------------ life cycle
    def activate(self, q0, stamp_ns: int = 0) -> Measurement:
        """The first time: the backend comes up holding q(0) and the supervisor starts
        ``waiting``, the activation's sample stamped ``stamp_ns`` (the drives' clock: the
        watchdog counts from it); after a :meth:`deactivate`: back to ``waiting`` (a fresh
        command needed)."""
        if self.supervisor is None:
            self.tick_ns = self.sample_ns = int(stamp_ns)
            m = self.measurement = self.aligned(self.backend.activate(q0))
            # the supervisor decides when the drives hold; the backend's hold() does the
            # holding (the hold torque the supervisor computes then only counts in torque_clipped)
            self.supervisor = self.settings.supervisor(self.robot, m.motor_position, m.cable_tension)
        else:
            self.supervisor.activate()
        return self.measurement

    def deactivate(self) -> None:
        """The quick-stop hold, asked for (supervisor ``inactive``): samples go on."""
        if self.supervisor is not None:
            m = self.measurement
            self.supervisor.deactivate(m.motor_position, m.cable_tension)

    def aligned(self, sample: Measurement) -> Measurement:
        """A backend's sample in the robot config's name order (Rejected naming a mismatch)."""
        return sample.aligned(self.joints, self.motors, self.cables)

    # ------------------------------------------------------------------ operator
    def estop(self, who: str) -> None:
        m = self.measurement
        self.supervisor.trip(ESTOP, f'e-stop ({who})', m.motor_position, m.cable_tension)

    def reset(self) -> tuple[bool, str]:
        """The supervisor's reset, refused while the wired e-stop chain is still open."""
        sup = self.supervisor
        pressed = self.estop_input()
        if pressed and sup.state == ESTOP:
            return False, f'the hardware e-stop is still pressed ({pressed}): reset refused, drives holding'
        return sup.reset()

    # ------------------------------------------------------------------ commands
    def command(self, tau_m, stamp_ns: int, arrival_ns: int) -> bool:
        """A validated motor command for the sample ``stamp_ns`` reached the drives at
        ``arrival_ns`` (the drives' clock).  False: ignored (latched, or inactive)."""
        if not self.supervisor.command_received(tau_m, self.tick_ns, stamp_ns):
            return False
        index = self.pending.pop(stamp_ns, None)
        if index is not None:
            if self.first_commanded is None:
                self.first_commanded = index
            self.commanded += 1
            self.in_time += stamp_ns == self.sample_ns
        self.latency = (arrival_ns - stamp_ns) * 1e-9
        self.receipts.append((stamp_ns, arrival_ns))
        return True

    def take_receipts(self) -> list[tuple[int, int]]:
        """The commands received since the previous call, (sample stamp, arrival) each."""
        receipts, self.receipts = self.receipts, []
        return receipts

    # ------------------------------------------------------------------ the tick
    def tick(self, stamp_ns: int, later: Sequence[tuple[int, int, np.ndarray]] = ()) -> Measurement | None:
        """One cycle for the sample stamped ``stamp_ns``: judge, write or hold, read, count.

        ``later``: (arrival, sample stamp, tau_m) of commands arriving inside the period this
        tick integrates, in arrival order (a simulated link only; empty on hardware).
        Returns the sample, or None when the backend's read failed (the drives then hold)."""
        sup, backend = self.supervisor, self.backend
        previous_tick = self.tick_ns
        self.tick_ns = stamp_ns
        m = self.measurement
        tau = sup.torque(stamp_ns, m.motor_position, m.motor_velocity, m.cable_tension)
        if sup.slack_events != self.slack_seen:      # a slack-cable fault (reaction warn: only this)
            self.slack_seen = sup.slack_events
            self.log('slack_cable', f'{sup.slack_reason} at sample {stamp_ns * 1e-9:.3f}', 'error')
        self.apply(tau)
        if later:
            start = stamp_ns - self.period_ns
            self.tick_ns = previous_tick         # judged on the node's last tick, as between ticks
            for k, (arrival, stamp, tau_m) in enumerate(later):
                self.command(tau_m, stamp, arrival)
                if k + 1 < len(later) and later[k + 1][0] == arrival:
                    continue                     # commands arriving together act together
                tau = sup.torque(stamp_ns, m.motor_position, m.motor_velocity, m.cable_tension)
                backend.stage((arrival - start) / 1e9, tau if sup.state == RUNNING else None)
            self.tick_ns = stamp_ns
        try:
            m = self.measurement = self.aligned(backend.read())
        except (HardwareError, Rejected) as exc:   # a device fault, or a sample misnamed
            # no sample this tick: the drives hold, the controllers see none (their own
            # bounded ages act), and it is loud
            self.backend_errors += 1
            self.log('backend_error', f'hardware backend read failed at sample {stamp_ns * 1e-9:.3f}: {exc}',
                     'error')
            sup.trip(SAFE, f'hardware backend: {exc}', m.motor_position, m.cable_tension)
            backend.hold()
            return None
        pressed = self.estop_input()    # the wired e-stop chain, as the drives reported it
        if pressed != self.hardware_estop:
            self.hardware_estop = pressed
            self.log('hardware_estop', f'hardware e-stop: {pressed}' if pressed else
                     'hardware e-stop released: the drives stay latched until a reset',
                     'error' if pressed else 'warning')
        if pressed and sup.state != ESTOP:
            sup.trip(ESTOP, f'hardware e-stop: {pressed}', m.motor_position, m.cable_tension)
            backend.hold()
        self.sample_ns = stamp_ns
        self.pending[stamp_ns] = self.published
        self.published += 1
        if len(self.pending) > PENDING:
            del self.pending[next(iter(self.pending))]
        return m

    def apply(self, tau) -> None:
        """Running: the drives take the supervisor's torque; otherwise they hold."""
        sup = self.supervisor
        if sup.state == RUNNING:
            try:
                self.backend.write(tau)
                return
            except CommandRejected as exc:   # the supervisor's own output: a bug, never hidden
                m = self.measurement
                sup.trip(SAFE, f'drives refused the command: {exc}', m.motor_position, m.cable_tension)
        self.backend.hold()

    # ------------------------------------------------------------------ reports
    def samples_since_commanded(self) -> int:
        """Samples read from the first one that got a command: the coverage denominator."""
        return 0 if self.first_commanded is None else self.published - self.first_commanded

    def state_values(self, tick_late: float = 0.0) -> dict:
        """The drives' ~/state values at this tick (docs/INTERFACES.md, hardware_node/state)."""
        sup, m = self.supervisor, self.measurement
        return {'state': STATE_CODES[sup.state], 'trips': sup.trips, 'torque_clipped': sup.torque_clipped,
                'samples': self.samples_since_commanded(), 'commanded': self.commanded,
                'in_time': self.in_time, 'stale': int(sup.stale), 'stale_events': sup.stale_events,
                'guard_hold': int(sup.guard_hold), 'command_latency': self.latency,
                'tick_late': tick_late, 'applied_torque': m.motor_torque}

    def report(self) -> dict:
        """The drives' figures for /diagnostics: the supervisor's state, trips and holds, the
        coverage counts and the limits in force."""
        sup = self.supervisor
        return {'state': sup.state, 'reason': sup.reason, 'trips': sup.trips,
                'torque_clipped': sup.torque_clipped, 'samples': self.samples_since_commanded(),
                'commanded': self.commanded, 'in_time': self.in_time,
                'stale_events': sup.stale_events, 'stale_ticks': sup.stale_ticks,
                'backend_errors': self.backend_errors, 'guard_hold_ticks': sup.guard_ticks,
                'slack_events': sup.slack_events, 'hardware_estop': self.hardware_estop or 'closed',
                'torque_limit': np.round(sup.torque_limit, 6).tolist(), 'tension_limit': sup.tension_limit}

    def backend_limits(self) -> tuple[list | None, float | None]:
        """(torque limit per motor [N m], tension limit [N]) the backend holds now, where it
        says (the plant backend does): what a test compares with the supervisor's."""
        torque = getattr(self.backend, 'torque_limit', None)
        tension = getattr(self.backend, 'tension_limit', None)
        return (None if torque is None else np.asarray(torque, float).tolist(),
                None if tension is None else float(tension))
