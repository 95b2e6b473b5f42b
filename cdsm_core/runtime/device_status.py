"""Per-device health for /diagnostics: one status per drive, load cell and encoder.

ROS-free; the hardware node feeds it every sample and publishes :meth:`DeviceMonitor.statuses`
as DiagnosticStatus entries beside its loop status (cdsm_ros/diagnostics.py ``Diagnostics``).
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


class _Kind:
    """The devices of one kind, as arrays (one entry per device): a sample costs a few vector ops."""

    def __init__(self, kind: str, names, faults: tuple[str, ...]):
        self.kind, self.names, self.fault_names = kind, list(names), faults
        k = len(self.names)
        self.total_samples = np.zeros(k, dtype=np.int64)
        self.total_faults = np.zeros(k, dtype=np.int64)
        self.last_ns = np.full(k, -1, dtype=np.int64)        # -1: never
        self.reset_window()

    def reset_window(self) -> None:
        k = len(self.names)
        self.count = np.zeros(k, dtype=np.int64)
        self.faults = np.zeros((len(self.fault_names), k), dtype=np.int64)
        self.low = np.full(k, np.inf)
        self.high = np.full(k, -np.inf)

    def record(self, stamps: np.ndarray, values: np.ndarray, flags: np.ndarray) -> None:
        """N samples: ``stamps`` (N,), ``values`` (N, devices), ``flags`` (N, faults, devices) bool."""
        if not len(stamps):
            return
        n = len(stamps)
        self.count += n
        self.total_samples += n
        self.last_ns[:] = int(stamps.max())
        self.low = np.fmin(self.low, np.nanmin(np.where(np.isfinite(values), values, np.nan), axis=0, initial=np.inf))
        self.high = np.fmax(self.high, np.nanmax(np.where(np.isfinite(values), values, np.nan), axis=0,
                                                 initial=-np.inf))
        per_fault = flags.sum(axis=0)
        self.faults += per_fault
        self.total_faults += per_fault.sum(axis=0)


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
        self.drives = _Kind('drive', motors, ('non-finite torque', 'torque at its limit'))
        self.load_cells = _Kind('load_cell', robot.cable_names,
                                ('non-finite reading', f'tension below {self.tension_low:g} N',
                                 f'tension above {self.tension_high:g} N'))
        self.encoders = _Kind('encoder', robot.joint_names, ('non-finite reading',))
        self.kinds = (self.drives, self.load_cells, self.encoders)
        self.window_start_ns: int | None = None
        self._pending: list[tuple] = []

    # ------------------------------------------------------------------ per sample
    def sample(self, stamp_ns: int, joint_position=None, joint_velocity=None, tension=None,
               motor_torque=None) -> None:
        """One sample at ``stamp_ns``; a source given as None sent nothing this time.  Only
        copied here (~5 us); judged in bulk when the statuses are asked for (or every
        ``BATCH`` samples, if nobody asks)."""
        if self.window_start_ns is None:
            self.window_start_ns = int(stamp_ns)
        copy = lambda a: None if a is None else np.array(a, dtype=float)   # noqa: E731
        q = copy(joint_position)
        dq = copy(joint_velocity) if joint_velocity is not None else (None if q is None else np.zeros_like(q))
        self._pending.append((int(stamp_ns), q, dq, copy(tension), copy(motor_torque)))
        if len(self._pending) >= self.BATCH:
            self._flush()

    BATCH = 5000     # a memory bound only: statuses() (1 Hz) judges the window long before

    def _flush(self) -> None:
        pending, self._pending = self._pending, []
        if not pending:
            return
        for kind, columns in ((self.encoders, (1, 2)), (self.load_cells, (3,)), (self.drives, (4,))):
            rows = [p for p in pending if p[columns[0]] is not None]
            if not rows:
                continue
            stamps = np.array([p[0] for p in rows], dtype=np.int64)
            values = np.array([p[columns[0]] for p in rows])
            finite = np.isfinite(values)
            if kind is self.encoders:
                rates = np.array([p[2] for p in rows])
                flags = (~(finite & np.isfinite(rates)))[:, None]
            elif kind is self.load_cells:
                flags = np.stack([~finite, finite & (values < self.tension_low),
                                  finite & (values > self.tension_high)], axis=1)
            else:
                flags = np.stack([~finite, finite & (np.abs(values) >= self.torque_limit)], axis=1)
            kind.record(stamps, values, flags)

    # ------------------------------------------------------------------ per diagnostics message
    def statuses(self, now_ns: int) -> list[DeviceStatus]:
        """Every device's status for the window ending at ``now_ns``; starts the next window
        (unless the window is shorter than ``min_window``: it goes on)."""
        self._flush()
        start = self.window_start_ns if self.window_start_ns is not None else now_ns
        duration_ns = max(int(now_ns) - start, 0)
        judged = duration_ns >= self.min_window_ns
        nominal = 1.0 / self.period
        out = []
        units = {'encoder': 'rad', 'load_cell': 'N', 'drive': 'N m'}
        for kind in self.kinds:
            for i, name in enumerate(kind.names):
                count = int(kind.count[i])
                values = {'samples_in_window': count, 'window_s': f'{duration_ns * 1e-9:.3f}',
                          'samples_total': int(kind.total_samples[i]), 'faults_total': int(kind.total_faults[i]),
                          'nominal_frequency_hz': f'{nominal:g}'}
                if count and np.isfinite(kind.low[i]):
                    values[f'min_{units[kind.kind]}'] = f'{kind.low[i]:.6g}'
                    values[f'max_{units[kind.kind]}'] = f'{kind.high[i]:.6g}'
                level, messages = OK, []
                for fault, counts in zip(kind.fault_names, kind.faults):
                    if counts[i]:
                        label = fault if kind.kind != 'drive' or 'limit' not in fault else \
                            f'{fault} {self.torque_limit[i]:g} N m'
                        values[f'fault: {label}'] = int(counts[i])
                        level = WARN
                        messages.append(f'{label} ({int(counts[i])} samples)')
                if judged:
                    frequency = count / (duration_ns * 1e-9)
                    values['frequency_hz'] = f'{frequency:.1f}'
                    if frequency < nominal * (1.0 - self.tolerance):
                        level = max(level, WARN)
                        messages.append(f'frequency too low ({frequency:.1f} Hz, nominal {nominal:g})')
                    elif frequency > nominal * (1.0 + self.tolerance):
                        level = max(level, WARN)
                        messages.append(f'frequency too high ({frequency:.1f} Hz, nominal {nominal:g})')
                last = int(kind.last_ns[i])
                if last < 0 or now_ns - last > self.stale_after_ns:
                    level = STALE
                    quiet = 'never' if last < 0 else f'{(now_ns - last) * 1e-9:.2f} s ago'
                    messages = [f'no data (last sample {quiet})']
                out.append(DeviceStatus(f'{self.node}: {kind.kind.replace("_", " ")} {name}',
                                        f'{kind.kind}:{name}', level, '; '.join(messages) or 'ok', values))
        if judged:
            self.window_start_ns = int(now_ns)
            for kind in self.kinds:
                kind.reset_window()
        return out
