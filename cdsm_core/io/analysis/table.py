"""The comparison table: one column per run (law), one row per metric, and each run's
health events under it.  Row titles name only what the runs' path defines: P2 only for the
paper's path, and the "after" rows by their time (and, on another path, by its event).
"""
from __future__ import annotations

import math
import sys
from collections.abc import Sequence

from cdsm_core.io.analysis.metrics import RunMetrics
from cdsm_core.io.analysis.run import PLUG_PATH

__all__ = ['format_table', 'print_table']


_ROWS = [
    ('RMS ||q~|| whole run [rad]', 'q_rms', 1.0, '{:.3e}'),
    ('max ||q~|| whole run [rad]', 'q_max', 1.0, '{:.3e}'),
    ('RMS ||q~|| t >= 1 s [rad]', 'q_rms_after_1s', 1.0, '{:.3e}'),
    ('max ||q~|| t >= 1 s [rad]', 'q_max_after_1s', 1.0, '{:.3e}'),
    ('RMS ||q~|| after switch [rad]', 'q_rms_after_switch', 1.0, '{:.3e}'),
    ('max ||q~|| after switch [rad]', 'q_max_after_switch', 1.0, '{:.3e}'),
    ('EE path error RMS [mm]', 'ee_rms', 1e3, '{:.2f}'),
    ('EE path error max [mm]', 'ee_max', 1e3, '{:.2f}'),
    ('EE error at P2 (final hold) [mm]', 'ee_final', 1e3, '{:.2f}'),
    ('tension tracking RMS [N]', 'tension_rms', 1.0, '{:.2f}'),
    ('min tension [N]', 'tension_min', 1.0, '{:.1f}'),
    ('max tension [N]', 'tension_max', 1.0, '{:.1f}'),
    ('mean total tension [N]', 'tension_total_mean', 1.0, '{:.1f}'),
    ('infeasible cycles', 'infeasible', None, '{}'),
    ('final ||pi~||', 'pi_error_final', 1.0, '{:.3f}'),
    ('final zeta_hat', 'zeta_hat_final', 1.0, '{:.3f}'),
    ('samples commanded at the drive [%]', 'commanded', 1e2, '{:.2f}'),
    ('samples commanded in time [%]', 'in_time', 1e2, '{:.2f}'),
    ('latency sample->drive p50 [ms]', 'latency_p50', 1e3, '{:.2f}'),
    ('latency sample->drive p99 [ms]', 'latency_p99', 1e3, '{:.2f}'),
    ('latency sample->drive max [ms]', 'latency_max', 1e3, '{:.2f}'),
    # older bags without receipts: measured at the recorder, which is not the drive
    ('latency at the recorder p50 [ms]', 'latency_p50', 1e3, '{:.2f}'),
    ('latency at the recorder p99 [ms]', 'latency_p99', 1e3, '{:.2f}'),
    ('latency at the recorder max [ms]', 'latency_max', 1e3, '{:.2f}'),
    ('samples commanded at the recorder [%]', 'command_fraction', 1e2, '{:.2f}'),
    ('hardware trip at t [s]', 'trip_time', 1.0, '{:.3f}'),
    ('stale-command holds', 'stale_holds', None, '{}'),
    ('stale-command hold time [s]', 'stale_time', 1.0, '{:.3f}'),
    ('holds (drives not applying) mid-path', 'holds', None, '{}'),
    ('peak tension 1 s after a resume [N]', 'peak_after_resume', 1.0, '{:.1f}'),
    ('hardware samples', 'samples', None, '{}'),
    ('run duration [s]', 'duration', 1.0, '{:.3f}'),
]


def _value(m: RunMetrics, title: str, attr: str):
    """The cell value; the latency rows hold only the runs measured where the title says."""
    if attr.startswith('latency_'):
        source = 'recorder' if 'recorder' in title else 'drive'
        return getattr(m, attr) if m.latency_source == source else None
    if attr == 'holds':               # a row only for runs that were held
        return m.holds or None
    if attr == 'commanded' and not m.receipts_recorded:
        return _NOT_RECORDED          # unknown, not 100 %
    return getattr(m, attr)


class _Text(str):
    pass


_NOT_RECORDED = _Text('no receipts')


def _cell(value, scale, fmt) -> str:
    if value is None:
        return '-'
    if isinstance(value, _Text):
        return str(value)
    if isinstance(value, float) and math.isnan(value):
        return '-'
    return fmt.format(value * scale if scale is not None else value)


def _after(m: RunMetrics) -> str:
    """The "after switch" rows' window: its time, and on a path other than the paper's what
    the path does there (the paper's table has always said just the time)."""
    window = f't >= {m.switch_time:g} s'
    if m.trajectory != PLUG_PATH and m.switch_event:
        return f'after the {m.switch_event} ({window})'
    return window


def format_table(metrics: Sequence[RunMetrics]) -> str:
    """A text table, one column per run (law); rows without any value are left out.  Under
    it, each run's health events (``<label> health: ...``, or ``<label> health: ok``)."""
    header = ['metric'] + [m.label for m in metrics]
    rows = []
    for title, attr, scale, fmt in _ROWS:
        cells = [_cell(_value(m, title, attr), scale, fmt) for m in metrics]
        if all(c == '-' for c in cells):
            continue
        if attr.endswith('_after_switch'):
            title = title.replace('after switch', _after(metrics[0]))
        if attr == 'ee_final' and not all(m.trajectory == PLUG_PATH for m in metrics):
            title = 'EE error over the final hold [mm]'       # P2 is the plug path's
        rows.append([title] + cells)
    widths = [max(len(r[i]) for r in [header] + rows) for i in range(len(header))]
    lines = ['  '.join(h.ljust(w) if i == 0 else h.rjust(w) for i, (h, w) in enumerate(zip(header, widths)))]
    lines.append('  '.join('-' * w for w in widths))
    for r in rows:
        lines.append('  '.join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths))))
    # under the table, one line per event, so a tripped run cannot pass for a normal one
    lines.append('')
    for m in metrics:
        lines.extend(f'{m.label} health: {event}' for event in (m.health or ['ok']))
    return '\n'.join(lines)


def print_table(metrics: Sequence[RunMetrics], file=None) -> None:
    """Print :func:`format_table` (to stdout by default)."""
    print(format_table(metrics), file=file or sys.stdout)
