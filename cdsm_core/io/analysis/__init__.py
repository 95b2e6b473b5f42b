"""Metrics, comparison table and the paper's figures (7-18) from run bags.

One analyzer for the headless simulation and the ROS graph: both write the same topics
(README, "Topics"). One module per job, each with its definitions in its docstring:

- :mod:`~cdsm_core.io.analysis.run`: a bag as a :class:`Run` (:func:`load_run`), the run
  window, the path it followed (:class:`PathInfo`) and the alignment helpers;
- :mod:`~cdsm_core.io.analysis.tracking`: joint, end-effector path and tension errors over time;
- :mod:`~cdsm_core.io.analysis.health`: command receipts, latency, trips, stale holds,
  infeasible cycles, ``/diagnostics`` counters;
- :mod:`~cdsm_core.io.analysis.metrics`: :class:`RunMetrics` of one run, its health events
  and :func:`run_problems` (what makes a run bad);
- :mod:`~cdsm_core.io.analysis.table`: the comparison table;
- :mod:`~cdsm_core.io.analysis.figures`: the figures (matplotlib, imported only there, lazily);
- :mod:`~cdsm_core.io.analysis.cli`: ``cdsm analyze`` and :func:`analyze_bags`.

The names callers use are re-exported here.
"""
from cdsm_core.io.analysis.cli import analyze_bags, analyze_main
from cdsm_core.io.analysis.figures import plot_runs
from cdsm_core.io.analysis.health import (command_receipts, hardware_health, health_spans, latency,
                                          recorder_latency, topic_rates)
from cdsm_core.io.analysis.metrics import (MIN_COMMANDED, RunMetrics, analyze_bag, compute_metrics,
                                           health_events, run_problems)
from cdsm_core.io.analysis.run import PathInfo, Run, load_run
from cdsm_core.io.analysis.table import format_table, print_table
from cdsm_core.io.analysis.tracking import (HOLD_TOLERANCE, joint_error, path_error, planar_pose, plug_pose,
                                            tension_error)

__all__ = ['HOLD_TOLERANCE', 'MIN_COMMANDED', 'PathInfo', 'Run', 'RunMetrics', 'analyze_bag', 'analyze_bags',
           'analyze_main', 'command_receipts', 'compute_metrics', 'format_table', 'hardware_health',
           'health_events', 'health_spans', 'joint_error', 'latency', 'load_run', 'path_error',
           'planar_pose', 'plot_runs', 'plug_pose', 'print_table', 'recorder_latency', 'run_problems',
           'tension_error', 'topic_rates']
