"""Per-device health for /diagnostics: one status per drive, load cell and encoder.

ROS-free; the hardware node feeds it every sample and publishes :meth:`DeviceMonitor.statuses`
as DiagnosticStatus entries beside its loop status (cdsm_ros/common.py ``Diagnostics``).
After diagnostic_updater's conventions:

* one status per device, named ``<prefix>: <kind> <device>`` (the hardware node's prefix is the
  robot's name: ``cdsm_3dof_ev_charger: drive motor_1``; not the node's, whose own status the
  bring-up and the analysis find by ``hardware_node`` in its name), with its own
  ``hardware_id`` (``drive:motor_1``, ``load_cell:cable_1``, ``encoder:joint_1``);
* levels judge the *current window* only (the samples since the previous ``statuses`` call):
  WARN while a fault occurs in it, back to OK in the first window without one; never latched
  (the counts since start stay in the values);
* STALE (3) when the device's source has given no sample for ``stale_after`` seconds
  (or never did);
* a frequency check as diagnostic_updater's FrequencyStatus: samples in the window over its
  duration, WARN outside [f (1 - tolerance), f (1 + tolerance)] of the nominal f = 1 / period
  (250 Hz, tolerance 0.1 as FrequencyStatus's default); judged only on windows of at least
  ``min_window`` (a status sent at once on an event may close a short window).

Faults: an encoder's position or velocity non-finite; a load cell's tension non-finite or
outside the robot's tension bounds [tau_min, tau_max]; a drive's torque non-finite or at its
limit (|tau| >= limit, i.e. clipped).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cdsm_core.config import CONTROL_PERIOD

__all__ = ['OK', 'WARN', 'ERROR', 'STALE', 'DeviceStatus', 'DeviceMonitor']

OK, WARN, ERROR, STALE = 0, 1, 2, 3


@dataclass
class DeviceStatus:
    """One DiagnosticStatus: level, name, message, hardware_id, values (key -> str)."""

    name: str
    hardware_id: str
    level: int
    message: str
    values: dict = field(default_factory=dict)


@dataclass
class _Device:
    kind: str
    name: str
    count: int = 0              # samples in the window
    faults: dict = field(default_factory=dict)     # fault -> count in the window
    total_samples: int = 0
    total_faults: int = 0
    last_ns: int | None = None  # stamp of the newest sample
    low: float = np.inf
    high: float = -np.inf


class DeviceMonitor:
    """Window statistics of every device of a robot (``robot``: cdsm_core.model.robot.Robot).

    ``torque_limit``: the drives' limit [N m] (scalar or one per motor; default the drive's
    rated torque); ``tension_bounds``: (low, high) [N] (default the robot's tension bounds)."""

    def __init__(self, robot, node: str = 'cdsm', period: float = CONTROL_PERIOD,
                 torque_limit=None, tension_bounds=None, tolerance: float = 0.1,
                 stale_after: float = 0.5, min_window: float = 0.25):
        self.node = node
        self.period = float(period)
        self.tolerance = float(tolerance)
        self.stale_after_ns = int(stale_after * 1e9)
        self.min_window_ns = int(min_window * 1e9)
        m = robot.m
        limit = robot.drive.torque_limit if torque_limit is None else torque_limit
        self.torque_limit = np.broadcast_to(np.asarray(limit, float), (m,)).copy()
        low, high = ((robot.cables.tension_min, robot.cables.tension_max) if tension_bounds is None
                     else tension_bounds)
        self.tension_low, self.tension_high = float(low), float(high)
        motors = [f'motor_{i + 1}' for i in range(m)]
        self.encoders = [_Device('encoder', name) for name in robot.joint_names]
        self.load_cells = [_Device('load_cell', name) for name in robot.cable_names]
        self.drives = [_Device('drive', name) for name in motors]
        self.window_start_ns: int | None = None

    @property
    def devices(self) -> list[_Device]:
        return self.drives + self.load_cells + self.encoders

    # ------------------------------------------------------------------ per sample
    @staticmethod
    def _record(device: _Device, stamp_ns: int, value: float, faults: list[str]) -> None:
        device.count += 1
        device.total_samples += 1
        device.last_ns = stamp_ns
        if np.isfinite(value):
            device.low = min(device.low, value)
            device.high = max(device.high, value)
        for fault in faults:
            device.faults[fault] = device.faults.get(fault, 0) + 1
            device.total_faults += 1

    def sample(self, stamp_ns: int, joint_position=None, joint_velocity=None, tension=None,
               motor_torque=None) -> None:
        """One sample at ``stamp_ns``; a source given as None sent nothing this time."""
        if self.window_start_ns is None:
            self.window_start_ns = int(stamp_ns)
        if joint_position is not None:
            q = np.asarray(joint_position, float)
            dq = np.asarray(joint_velocity if joint_velocity is not None else np.zeros_like(q), float)
            for device, a, b in zip(self.encoders, q, dq):
                faults = [] if np.isfinite(a) and np.isfinite(b) else ['non-finite reading']
                self._record(device, stamp_ns, float(a), faults)
        if tension is not None:
            for device, t in zip(self.load_cells, np.asarray(tension, float)):
                if not np.isfinite(t):
                    faults = ['non-finite reading']
                elif t < self.tension_low:
                    faults = [f'tension below {self.tension_low:g} N']
                elif t > self.tension_high:
                    faults = [f'tension above {self.tension_high:g} N']
                else:
                    faults = []
                self._record(device, stamp_ns, float(t), faults)
        if motor_torque is not None:
            for device, tau, limit in zip(self.drives, np.asarray(motor_torque, float), self.torque_limit):
                if not np.isfinite(tau):
                    faults = ['non-finite torque']
                elif abs(tau) >= limit:
                    faults = [f'torque at its limit {limit:g} N m']
                else:
                    faults = []
                self._record(device, stamp_ns, float(tau), faults)

    # ------------------------------------------------------------------ per diagnostics message
    def statuses(self, now_ns: int) -> list[DeviceStatus]:
        """Every device's status for the window ending at ``now_ns``; starts the next window
        (unless the window is shorter than ``min_window``: it goes on)."""
        start = self.window_start_ns if self.window_start_ns is not None else now_ns
        duration_ns = max(int(now_ns) - start, 0)
        judged = duration_ns >= self.min_window_ns
        nominal = 1.0 / self.period
        out = []
        units = {'encoder': 'rad', 'load_cell': 'N', 'drive': 'N m'}
        for d in self.devices:
            values = {'samples_in_window': d.count, 'window_s': f'{duration_ns * 1e-9:.3f}',
                      'samples_total': d.total_samples, 'faults_total': d.total_faults,
                      'nominal_frequency_hz': f'{nominal:g}'}
            if d.count:
                values[f'min_{units[d.kind]}'] = f'{d.low:.6g}'
                values[f'max_{units[d.kind]}'] = f'{d.high:.6g}'
            for fault, count in d.faults.items():
                values[f'fault: {fault}'] = count
            level, messages = OK, []
            if d.faults:
                level = WARN
                messages += [f'{fault} ({count} samples)' for fault, count in d.faults.items()]
            if judged:
                frequency = d.count / (duration_ns * 1e-9)
                values['frequency_hz'] = f'{frequency:.1f}'
                if frequency < nominal * (1.0 - self.tolerance):
                    level = max(level, WARN)
                    messages.append(f'frequency too low ({frequency:.1f} Hz, nominal {nominal:g})')
                elif frequency > nominal * (1.0 + self.tolerance):
                    level = max(level, WARN)
                    messages.append(f'frequency too high ({frequency:.1f} Hz, nominal {nominal:g})')
            if d.last_ns is None or now_ns - d.last_ns > self.stale_after_ns:
                level = STALE
                quiet = 'never' if d.last_ns is None else f'{(now_ns - d.last_ns) * 1e-9:.2f} s ago'
                messages = [f'no data (last sample {quiet})']
            out.append(DeviceStatus(f'{self.node}: {d.kind.replace("_", " ")} {d.name}', f'{d.kind}:{d.name}',
                                    level, '; '.join(messages) or 'ok', values))
        if judged:
            self.window_start_ns = int(now_ns)
            for d in self.devices:
                d.count, d.faults, d.low, d.high = 0, {}, np.inf, -np.inf
        return out
