"""The paper's figures (7-18) of one run or several overlaid (:func:`plot_runs`).

Labels say only what the run's path defines (``Run.trajectory``): P0, P1 and P2 and the
arc-to-line switch on the paper's path; on a ``joint_via_points`` path the dotted line is
the last via point and the path carries no P labels.

matplotlib is imported only when a figure is drawn (Agg backend): reading bags and
printing the table never need it.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from cdsm_core.io.analysis.health import health_spans
from cdsm_core.io.analysis.run import PathInfo, Run, _window
from cdsm_core.io.analysis.tracking import _true_parameters, joint_error, path_error, planar_pose, tension_error
from cdsm_core.io.topics import HIGH_STATE

__all__ = ['plot_runs']


def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _safe(label: str) -> str:
    return ''.join(c if c.isalnum() or c in '-_' else '_' for c in label)


def _robot_geometry(robot):
    if robot is None:
        return (0.0, 0.0, -1.0), (0, 2)
    return tuple(robot.end_effector.approach_axis), tuple(robot.plane_axes)


#: figure shading per health span kind: (color, alpha, legend text)
_SPAN_STYLE = {
    'tripped': ('tab:red', 0.18, 'hardware safe / e-stop'),
    'stale': ('tab:orange', 0.35, 'stale-command hold'),
    'infeasible': ('0.45', 0.25, 'infeasible tension distribution'),
}


def plot_runs(runs: Sequence[Run], out_dir: str | Path, robot=None,
              switch_time: float | None = None) -> list[Path]:
    """Write the paper's figures for one run or several overlaid; returns the PNG paths.

    - ``paths.png`` (Figs. 7, 12, 17): desired and actual end-effector paths in the plane.
    - ``joint_error.png`` (Figs. 8, 13): ||q~|| vs time (linear and log scale).
    - ``parameter_error.png`` (Figs. 9, 14a): ||pi~|| = ||pi_hat - pi|| and its identifiable part.
    - ``zeta_hat.png`` (Fig. 14b): zeta-hat of Theorem 2.
    - ``trajectories.png`` (Figs. 10, 15): desired vs actual in joint and operational space.
    - ``tensions_<law>.png`` (Figs. 11, 16, 18): planned vs actual cable tensions, per law.

    Every time axis has a dotted line at ``switch_time`` (None: where the first run's path
    enters its last phase, ``PathInfo.phase_start``) and shades where the run was unhealthy (:func:`health_spans`): hardware
    safe / e-stop red, stale-command holds orange, infeasible cycles grey, each with a
    legend entry; a clean run draws none of them.
    """
    plt = _plt()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    approach, plane = _robot_geometry(robot)
    colors = plt.rcParams['axes.prop_cycle'].by_key()['color']

    def save(fig, name):
        path = out / name
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)

    path = runs[0].trajectory if runs else PathInfo()
    if switch_time is None or switch_time == path.phase_start:
        switch_time, event = path.phase_start, path.phase_event
    else:
        event = f't = {switch_time:g} s'

    def switch_line(ax):
        ax.axvline(switch_time, color='0.6', lw=0.8, ls=':')

    # what went wrong, on every time axis: a clean run adds nothing
    spans = {id(r): health_spans(r) for r in runs}

    def shade(ax, only: Run | None = None):
        for r in runs if only is None else [only]:
            for kind, (color, alpha, text) in _SPAN_STYLE.items():
                label = f'{text} ({r.label})' if len(runs) > 1 and only is None else text
                for k, (a, b) in enumerate(spans[id(r)][kind]):
                    # an edge line keeps a single 4 ms cycle visible on a 10 s axis
                    ax.axvspan(a, b, color=color, alpha=alpha, lw=0.6, zorder=0,
                               label=label if k == 0 else None)

    # Figs. 7/12/17: paths
    paths = [(r, path_error(r, robot)) for r in runs]
    if any(pe is not None for _, pe in paths):
        fig, ax = plt.subplots(figsize=(6.4, 5.2))
        drawn_ref = False
        for i, (r, pe) in enumerate(paths):
            if pe is None:
                continue
            if not drawn_ref:
                ref = pe['reference']
                ax.plot(ref[:, plane[0]], ref[:, plane[1]], 'k--', lw=1.6, label='desired')
                plug = r.trajectory.plug_points          # only the paper's path has P0, P1, P2
                for k, name in ((0, 'P0'), (-1, 'P2')) if plug else ():
                    ax.annotate(name, (ref[k, plane[0]], ref[k, plane[1]]), textcoords='offset points',
                                xytext=(5, 5))
                sw = np.searchsorted(pe['t'], r.trajectory.switch_time)
                if plug and 0 < sw < len(pe['t']):
                    ax.plot(ref[sw, plane[0]], ref[sw, plane[1]], 'ko', ms=4)
                    ax.annotate('P1', (ref[sw, plane[0]], ref[sw, plane[1]]), textcoords='offset points',
                                xytext=(5, -12))
                drawn_ref = True
            p = pe['position']
            ax.plot(p[:, plane[0]], p[:, plane[1]], color=colors[i % len(colors)], lw=1.2,
                    label=f'{r.label} (actual)')
        ax.set_xlabel('x [m]')
        ax.set_ylabel('z [m]')
        ax.set_aspect('equal', adjustable='datalim')
        ax.grid(alpha=0.3)
        ax.legend()
        ax.set_title('End-effector path: desired and actual')
        fig.tight_layout()
        save(fig, 'paths.png')

    # Figs. 8/13: ||q~||
    errors = [(r, joint_error(r)) for r in runs]
    if any(je is not None for _, je in errors):
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
        for i, (r, je) in enumerate(errors):
            if je is None:
                continue
            t, _, _, qt = je
            norm = np.linalg.norm(qt, axis=1)
            ax1.plot(t, norm, color=colors[i % len(colors)], lw=1.0, label=r.label)
            ax2.semilogy(t, np.maximum(norm, 1e-12), color=colors[i % len(colors)], lw=1.0, label=r.label)
        for ax in (ax1, ax2):
            switch_line(ax)
            shade(ax)
            ax.grid(alpha=0.3)
            ax.set_ylabel('||q~|| [rad]')
        ax1.legend()
        ax2.set_xlabel('t [s]')
        ax1.set_title(f'Norm of the joint-tracking error (dotted: {event})')
        fig.tight_layout()
        save(fig, 'joint_error.png')

    # Figs. 9/14a: ||pi~||
    pi = _true_parameters(robot)
    states = []
    for r in runs:
        st = r.get(HIGH_STATE)
        named = st.named() if st is not None and st.position is not None else {}
        states.append((r, st, named))
    if pi is not None and any('pi_hat' in nd and nd['pi_hat'].shape[-1] == pi.size for _, _, nd in states):
        ident = robot.identifiability()
        null = np.asarray(ident['null_space'])
        fig, ax = plt.subplots(figsize=(7, 4))
        for i, (r, st, nd) in enumerate(states):
            if 'pi_hat' not in nd or nd['pi_hat'].shape[-1] != pi.size:
                continue
            keep = _window(r, st.stamp)
            t = st.stamp[keep] - (r.t0 if not math.isnan(r.t0) else 0.0)
            tilde = nd['pi_hat'][keep] - pi
            c = colors[i % len(colors)]
            ax.plot(t, np.linalg.norm(tilde, axis=1), color=c, lw=1.2, label=f'{r.label}: ||pi~||')
            if null.size:
                identifiable = tilde - (tilde @ null) @ null.T
                ax.plot(t, np.linalg.norm(identifiable, axis=1), color=c, lw=1.0, ls='--',
                        label=f'{r.label}: identifiable part')
        switch_line(ax)
        shade(ax)
        ax.set_xlabel('t [s]')
        ax.set_ylabel('||pi~||')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title(f'Parameter error pi~ = pi_hat - pi: only {ident["rank"]} of '
                     f'{ident["n_parameters"]} combinations are identifiable', fontsize=10)
        fig.tight_layout()
        save(fig, 'parameter_error.png')

    # Fig. 14b: zeta_hat
    if any('zeta_hat' in nd for _, _, nd in states):
        fig, ax = plt.subplots(figsize=(7, 3.5))
        for i, (r, st, nd) in enumerate(states):
            if 'zeta_hat' not in nd:
                continue
            keep = _window(r, st.stamp)
            t = st.stamp[keep] - (r.t0 if not math.isnan(r.t0) else 0.0)
            ax.plot(t, nd['zeta_hat'][keep], color=colors[i % len(colors)], lw=1.2, label=r.label)
        switch_line(ax)
        shade(ax)
        ax.set_xlabel('t [s]')
        ax.set_ylabel('zeta_hat')
        ax.grid(alpha=0.3)
        ax.legend()
        ax.set_title('Adaptive bound zeta_hat (Theorem 2)')
        fig.tight_layout()
        save(fig, 'zeta_hat.png')

    # Figs. 10/15: joint and operational trajectories
    if any(je is not None for _, je in errors):
        n = max(je[1].shape[1] for _, je in errors if je is not None)
        fig, axes = plt.subplots(max(n, 3), 2, figsize=(10, 2.2 * max(n, 3)), sharex=True, squeeze=False)
        drawn = False
        for i, ((r, je), (_, pe)) in enumerate(zip(errors, paths)):
            c = colors[i % len(colors)]
            if je is not None:
                t, q, q_d, _ = je
                for j in range(q.shape[1]):
                    if not drawn:
                        axes[j, 0].plot(t, q_d[:, j], 'k--', lw=1.4, label='desired')
                    axes[j, 0].plot(t, q[:, j], color=c, lw=1.0, label=r.label)
                    axes[j, 0].set_ylabel(f'q{j + 1} [rad]')
            if pe is not None:
                act = planar_pose(pe['position'], pe['orientation'], approach, plane)
                des = planar_pose(pe['reference'], pe['reference_orientation'], approach, plane)
                for j, name in enumerate(('x [m]', 'z [m]', 'phi [rad]')):
                    if not drawn:
                        axes[j, 1].plot(pe['t'], des[:, j], 'k--', lw=1.4, label='desired')
                    axes[j, 1].plot(pe['t'], act[:, j], color=c, lw=1.0, label=r.label)
                    axes[j, 1].set_ylabel(name)
            drawn = drawn or je is not None
        for ax in axes.ravel():
            switch_line(ax)
            shade(ax)
            ax.grid(alpha=0.3)
        axes[0, 0].legend(fontsize=8)
        axes[0, 0].set_title('Joint space')
        axes[0, 1].set_title('Operational space')
        for j in range(n, axes.shape[0]):      # fewer joints than the 3 operational rows
            axes[j, 0].set_visible(False)
        axes[n - 1, 0].xaxis.set_tick_params(labelbottom=True)
        axes[n - 1, 0].set_xlabel('t [s]')
        axes[-1, 1].set_xlabel('t [s]')
        fig.tight_layout()
        save(fig, 'trajectories.png')

    # Figs. 11/16/18: planned vs actual tensions, one figure per law
    for r in runs:
        te = tension_error(r)
        if te is None:
            continue
        m = te['measured'].shape[1]
        cols = 3 if m > 4 else max(m, 1)
        rows = int(math.ceil(m / cols))
        fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 2.6 * rows), sharex=True, squeeze=False)
        for k in range(m):
            ax = axes[k // cols, k % cols]
            if 'planned_all' in te:
                ax.plot(te['planned_t'], te['planned_all'][:, k], 'k--', lw=1.2, label='planned')
            ax.plot(te['t'], te['measured'][:, k], color=colors[0], lw=0.9, label='actual')
            ax.set_title(te['names'][k] if k < len(te['names']) else f'cable {k + 1}', fontsize=9)
            ax.set_ylabel('tension [N]')
            shade(ax, only=r)
            ax.grid(alpha=0.3)
        for k in range(m, rows * cols):
            axes[k // cols, k % cols].axis('off')
        axes[0, 0].legend(fontsize=8)
        for ax in axes[-1]:
            ax.set_xlabel('t [s]')
        fig.suptitle(f'{r.label}: planned and actual cable tensions')
        fig.tight_layout()
        save(fig, f'tensions_{_safe(r.label)}.png')
    return written
