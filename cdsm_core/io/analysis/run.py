"""One run's bag as the analysis reads it: :class:`Run`, :func:`load_run`, and the window,
interpolation and column-alignment helpers the metrics share.

The headless simulation and the ROS graph write the same topics (README, "Topics") into
rosbag2/MCAP bags, read here with :func:`cdsm_core.io.bag_reader.read_bag`; a namespaced run
(``/robot1/joint_states``) is found by suffix.

The run window: from the first to the last ``/joint_reference`` stamp; ``t`` is measured
from the first reference stamp, the trajectory's t = 0.

The path a run followed (:class:`PathInfo`, ``Run.trajectory``) comes from the bag's
``custom_data`` (``cdsm.trajectory``, ``cdsm.switch_time``, ``cdsm.via_times``, written by
:func:`cdsm_core.sim.recording.write_bag`); a bag that names none followed the paper's path
(the default experiment, the one ``cdsm run`` runs).
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cdsm_core.io.bag_format import BagError
from cdsm_core.io.bag_reader import TopicData, bag_info, read_bag
from cdsm_core.io.topics import (CABLE_TENSIONS, COMMAND_RECEIPTS, DIAGNOSTICS, END_EFFECTOR, END_EFFECTOR_REFERENCE,
                                 HARDWARE_STATE, HIGH_STATE, JOINT_REFERENCE, JOINT_STATES, LOW_STATE,
                                 MOTOR_COMMAND, TENSION_SETPOINT)

__all__ = ['DEFAULT_SWITCH_TIME', 'JOINT_VIA_POINTS', 'NAN', 'PLUG_PATH', 'PathInfo', 'Run', 'load_run']

#: the arc-to-line switch [s] of the paper's path, for the "after the switch" metrics
DEFAULT_SWITCH_TIME = 5.0

NAN = float('nan')

#: the trajectory types of cdsm_core/control/trajectory.py
PLUG_PATH = 'plug_path'
JOINT_VIA_POINTS = 'joint_via_points'


@dataclass(frozen=True)
class PathInfo:
    """The path a run followed, as far as the analysis needs it.

    ``plug_path`` (section 6.2.1): the arc P0 -> P1, the switch to the line at
    ``switch_time``, the line P1 -> P2, the hold at P2.  ``joint_via_points``: joint-space
    via points at ``via_times``, then the hold at the last one; no switch, no P0-P2."""
    kind: str = PLUG_PATH
    switch_time: float = DEFAULT_SWITCH_TIME      # plug_path only
    via_times: tuple[float, ...] = ()             # joint_via_points only

    @property
    def plug_points(self) -> bool:
        """Whether the path defines P0, P1 (the switch) and P2 (the plugging position)."""
        return self.kind == PLUG_PATH

    @property
    def phase_start(self) -> float:
        """Where the "after" metrics start [s]: the arc-to-line switch, or the last via point."""
        if self.kind == JOINT_VIA_POINTS and self.via_times:
            return self.via_times[-1]
        return self.switch_time

    @property
    def phase_event(self) -> str:
        """What happens at :attr:`phase_start`, in words."""
        return 'last via point' if self.kind == JOINT_VIA_POINTS and self.via_times else 'arc-to-line switch'

    def custom_data(self) -> dict[str, str]:
        """The bag ``custom_data`` entries that name this path (read back by :meth:`from_custom_data`)."""
        if self.kind == JOINT_VIA_POINTS:
            times = ' '.join(repr(float(t)) for t in self.via_times)
            return {'cdsm.trajectory': self.kind, 'cdsm.via_times': times}
        return {'cdsm.trajectory': self.kind, 'cdsm.switch_time': repr(float(self.switch_time))}

    @classmethod
    def from_custom_data(cls, custom: Mapping[str, str]) -> PathInfo:
        """The path a bag names; the paper's path (switch at 5 s) when it names none."""
        kind = custom.get('cdsm.trajectory') or PLUG_PATH
        try:
            if kind == JOINT_VIA_POINTS:
                return cls(kind, via_times=tuple(float(t) for t in str(custom.get('cdsm.via_times', '')).split()))
            if kind == PLUG_PATH:
                return cls(kind, switch_time=float(custom.get('cdsm.switch_time', DEFAULT_SWITCH_TIME)))
        except ValueError as err:
            raise BagError(f'custom_data of the path ({kind}) unreadable: {err}') from None
        raise BagError(f'custom_data cdsm.trajectory: unknown path type {kind!r} '
                       f'(expected {PLUG_PATH} or {JOINT_VIA_POINTS})')


@dataclass
class Run:
    """One bag's topics with a label (the law) and the run window [t0, t1] (stamps, s)."""
    label: str
    path: str
    topics: dict[str, TopicData]
    t0: float = NAN
    t1: float = NAN
    t0_ns: int | None = None      # exact window bounds: float s lose ns at wall-clock stamps
    t1_ns: int | None = None
    trajectory: PathInfo = field(default_factory=PathInfo)     # the path the run followed

    def get(self, topic: str) -> TopicData | None:
        data = self.topics.get(topic)
        return data if data is not None and len(data) else None


def _find(topics: Mapping[str, TopicData], name: str) -> TopicData | None:
    """A topic by its root name, or by suffix when the run was namespaced (/robot1/joint_states)."""
    if name in topics:
        return topics[name]
    matches = [v for k, v in topics.items() if k.endswith(name)]
    return matches[0] if len(matches) == 1 else None


def _canonical(topics: Mapping[str, TopicData]) -> dict[str, TopicData]:
    names = [JOINT_STATES, JOINT_REFERENCE, CABLE_TENSIONS, TENSION_SETPOINT, MOTOR_COMMAND,
             END_EFFECTOR, END_EFFECTOR_REFERENCE, HIGH_STATE, LOW_STATE, HARDWARE_STATE,
             COMMAND_RECEIPTS, DIAGNOSTICS]
    out = dict(topics)
    for name in names:
        found = _find(topics, name)
        if found is not None:
            out[name] = found
    return out


def load_run(path: str | Path, label: str | None = None) -> Run:
    """Read a bag; the label is ``custom_data['cdsm.law']`` if set, else the directory name;
    the path it followed from ``custom_data`` (:class:`PathInfo`)."""
    path = Path(path)
    topics = _canonical(read_bag(path))
    custom = bag_info(path)['custom_data']
    if label is None:
        label = custom.get('cdsm.law') or path.resolve().name
    run = Run(label=label, path=str(path), topics=topics, trajectory=PathInfo.from_custom_data(custom))
    ref = run.get(JOINT_REFERENCE)
    if ref is not None:
        run.t0, run.t1 = float(ref.stamp.min()), float(ref.stamp.max())
        run.t0_ns, run.t1_ns = int(ref.stamp_ns.min()), int(ref.stamp_ns.max())
    return run


def _window(run: Run, stamps: np.ndarray) -> np.ndarray:
    if math.isnan(run.t0):
        return np.ones(stamps.shape, dtype=bool)
    return (stamps >= run.t0 - 1e-12) & (stamps <= run.t1 + 1e-12)


def _interp(t_query: np.ndarray, t_ref: np.ndarray, values: np.ndarray) -> np.ndarray:
    order = np.argsort(t_ref, kind='stable')
    t_ref, values = t_ref[order], values[order]
    return np.column_stack([np.interp(t_query, t_ref, values[:, j]) for j in range(values.shape[1])])


def _align_columns(src: TopicData, names: Sequence[str], matrix: np.ndarray) -> np.ndarray:
    """Reorder ``matrix`` (columns named src.names) to ``names``."""
    if list(src.names) == list(names):
        return matrix
    missing = [n for n in names if n not in src.names]
    if missing:
        raise BagError(f'{src.topic} lacks {missing}')
    return matrix[:, [src.names.index(n) for n in names]]


def _in_window_ns(run: Run, ns: np.ndarray) -> np.ndarray:
    if run.t0_ns is None:
        return np.ones(ns.shape, dtype=bool)
    return (ns >= run.t0_ns) & (ns <= run.t1_ns)


def _t(run: Run, ns) -> np.ndarray | float:
    """Stamps [ns] -> t [s] from the trajectory start (differences first: exact at wall-clock stamps)."""
    base = run.t0_ns if run.t0_ns is not None else 0
    return (np.asarray(ns, dtype=np.int64) - base).astype(np.float64) * 1e-9
