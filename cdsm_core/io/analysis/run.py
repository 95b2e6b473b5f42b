"""One run's bag as the analysis reads it: :class:`Run`, :func:`load_run`, and the window,
interpolation and column-alignment helpers the metrics share.

The headless simulation and the ROS graph write the same topics (README, "Topics") into
rosbag2/MCAP bags, read here with :func:`cdsm_core.io.bag_reader.read_bag`; a namespaced run
(``/robot1/joint_states``) is found by suffix.

The run window: from the first to the last ``/joint_reference`` stamp; ``t`` is measured
from the first reference stamp, the trajectory's t = 0.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cdsm_core.io.bag_format import BagError
from cdsm_core.io.bag_reader import TopicData, bag_info, read_bag
from cdsm_core.io.topics import (CABLE_TENSIONS, COMMAND_RECEIPTS, DIAGNOSTICS, END_EFFECTOR, END_EFFECTOR_REFERENCE,
                                 HARDWARE_STATE, HIGH_STATE, JOINT_REFERENCE, JOINT_STATES, LOW_STATE,
                                 MOTOR_COMMAND, TENSION_SETPOINT)

__all__ = ['DEFAULT_SWITCH_TIME', 'NAN', 'Run', 'load_run']

#: the arc-to-line switch [s] of the paper's path, for the "after the switch" metrics
DEFAULT_SWITCH_TIME = 5.0

NAN = float('nan')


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
    """Read a bag; the label is ``custom_data['cdsm.law']`` if set, else the directory name."""
    path = Path(path)
    topics = _canonical(read_bag(path))
    if label is None:
        custom = bag_info(path)['custom_data']
        label = custom.get('cdsm.law') or path.resolve().name
    run = Run(label=label, path=str(path), topics=topics)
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
