"""cdsm_core.io.analysis.figures: what the figures state and shade."""
import os
import subprocess
import sys

import pytest
from synthetic_bags import DT, H_TICKS, ROOT, STALE_SPANS, TRIP_TICK

from cdsm_core.io.analysis.figures import plot_runs
from cdsm_core.io.analysis.run import load_run


def test_parameter_error_figure_states_identifiability(synthetic, tmp_path, monkeypatch):
    path, robot, _ = synthetic
    titles = []
    import matplotlib.axes
    original = matplotlib.axes.Axes.set_title

    def spy(self, label, *args, **kwargs):
        titles.append(label)
        return original(self, label, *args, **kwargs)
    monkeypatch.setattr(matplotlib.axes.Axes, 'set_title', spy)
    plot_runs([load_run(path)], tmp_path, robot)
    rank = robot.identifiability()['rank']
    assert any(f'only {rank} of {robot.n_parameters} combinations are identifiable' in s for s in titles)
    assert rank == 10 and robot.n_parameters == 13


def test_figures_shade_unhealthy_spans_only(unhealthy, clean, tmp_path, monkeypatch):
    import matplotlib.axes
    calls = []
    original = matplotlib.axes.Axes.axvspan

    def spy(self, a, b, *args, **kwargs):
        calls.append((a, b, kwargs.get('label'), kwargs.get('color')))
        return original(self, a, b, *args, **kwargs)
    monkeypatch.setattr(matplotlib.axes.Axes, 'axvspan', spy)
    plot_runs([load_run(clean[0])], tmp_path / 'clean')
    assert calls == []
    written = plot_runs([load_run(unhealthy[0])], tmp_path / 'bad')
    names = {p.name for p in written}
    assert {'joint_error.png', 'zeta_hat.png', 'trajectories.png'} <= names
    labels = {label for _, _, label, _ in calls if label}
    assert labels == {'hardware safe / e-stop', 'stale-command hold', 'infeasible tension distribution'}
    # joint_error (2 axes) + zeta_hat (1) + trajectories (3 x 2): each shades every span once
    per_axes = 1 + len(STALE_SPANS) + 2
    assert len(calls) == per_axes * (2 + 1 + 6)
    assert (TRIP_TICK * DT, (H_TICKS.max() + 1) * DT) == pytest.approx(next((a, b) for a, b, lab, _ in calls
                                                            if lab == 'hardware safe / e-stop'))


def test_only_drawing_a_figure_imports_matplotlib():
    """Reading bags, the metrics, the table and the CLI module load no matplotlib: only
    plot_runs imports it."""
    code = ('import sys, cdsm_core.io.analysis, cdsm_core.cli\n'
            'sys.exit(1 if "matplotlib" in sys.modules else 0)')
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, check=False,
                            env={**os.environ, 'PYTHONPATH': str(ROOT)})
    assert result.returncode == 0, result.stdout + result.stderr
