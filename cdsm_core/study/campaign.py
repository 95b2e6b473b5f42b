"""The Monte-Carlo campaign: many realisations of the uncertainty set, headless, in parallel.

One *run* is (law, realisation seed, gains): the law's controllers (nominal model) against
the realisation's plant (cdsm_core/sim/uncertainty.py) through the modelled loop and the
drive supervisor (run_law in experiment.py), reduced to one row of metrics (:func:`metrics`).
A run depends only on its (law, seed, gains), never on which worker ran it or in what
order, so the table is the same for any number of workers (test/study/test_campaign.py).

Per worker process, :func:`worker_context` loads the configs, builds the nominal robot and
plans the reference once; the numba kernels are compiled (or loaded from their cache) by
the first run of the worker.  Each run then builds only its realisation's true robot
(~5-7 ms: a Pinocchio model from the perturbed robot data) and its controllers.

Backends: ``processes`` (concurrent.futures, local processes) and ``dask`` (Dask
distributed: a LocalCluster of ``workers`` single-threaded processes, or the scheduler at
``scheduler``).  A run that raises is recorded as failed with its law, seed and the error,
never dropped.
"""
from __future__ import annotations

import math
import os
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cdsm_core.control import registry

#: the laws the campaign compares: every high-level law of the registry (the paper's three,
#: PD + gravity and the two ablations of Theorem 1)
CAMPAIGN_LAWS = registry.names(registry.HIGH)
AFTER = 5.0          # the paper's arc-to-line switch [s]
HOLD = 9.0           # the final hold at P2 starts here [s]
ETA_STRIDE = 10      # theory checks every 10th sample (40 ms: 250 a run; half the metrics' cost of 20 ms)
TENSION_MIN, TENSION_MAX = 20.0, 800.0


@dataclass(frozen=True)
class CampaignFiles:
    robot: str
    experiment: str
    controllers: str
    plant: str
    uncertainty: str


@dataclass(frozen=True)
class Task:
    law: str
    seed: int
    section: dict | None = None      # the law's controllers.yaml section (tuned gains); None = the file's
    duration: float | None = None    # None: the whole experiment (10 s)
    tag: str = ''                    # e.g. the trial number of a tuning study


_CONTEXT: dict = {}


def worker_context(files: CampaignFiles):
    """(ExperimentSetup, UncertaintySettings) of this process, built once per worker."""
    key = tuple(files.__dict__.values())
    ctx = _CONTEXT.get(key)
    if ctx is None:
        from cdsm_core.sim.experiment import ExperimentFiles, ExperimentSetup
        from cdsm_core.sim.uncertainty import load_uncertainty
        setup = ExperimentSetup.load(ExperimentFiles(Path(files.robot), Path(files.experiment),
                                                     Path(files.controllers), Path(files.plant)))
        ctx = (setup, load_uncertainty(files.uncertainty))
        _CONTEXT[key] = ctx
    return ctx


def run_task(files: CampaignFiles, task: Task) -> dict:
    """One run -> one row (failed = 1 with the error text if anything raised)."""
    row = {'law': task.law, 'seed': int(task.seed), 'tag': task.tag, 'failed': 0, 'error': '',
           'pid': os.getpid()}
    start = time.perf_counter()
    try:
        from cdsm_core.sim.experiment import run_law
        from cdsm_core.sim.loop_model import LoopModel
        from cdsm_core.sim.plant import Plant
        from cdsm_core.sim.uncertainty import draw
        setup, uncertainty = worker_context(files)
        real = draw(uncertainty, task.seed, setup.robot_data, setup.plant_data, setup.robot.plane_axes)
        plant = Plant.from_config(real.robot_data, real.plant_data, plant_path=files.plant, nominal=setup.robot)
        loop = LoopModel.from_config(real.plant_data, files.plant)
        rec = run_law(task.law, setup, duration=task.duration, loop=loop, plant=plant,
                      initial_offset=real.initial_offset, high_section=task.section, truth=True,
                      poses=False)
        row.update({f'draw_{k}': v for k, v in real.drawn.items()})
        row.update(metrics(rec, plant, setup.robot))
    except Exception as exc:            # recorded, never dropped
        row.update(failed=1, error=f'{type(exc).__name__}: {exc}'[:300],
                   traceback=traceback.format_exc()[-800:])
    row['wall_time'] = time.perf_counter() - start
    return row


def metrics(rec, plant, nominal) -> dict:
    """The campaign's per-run figures, from the recording and the plant's truth."""
    # only the series read here: turning every list of the recording into an array was most
    # of this function's cost
    a = {name: np.asarray(getattr(rec, name))
         for name in ('t', 'q', 'q_d', 'q_true', 'dq_true', 'tau0', 'tau0_true', 'high_state')}
    t = a['t']
    q_true, q_d = a['q_true'], a['q_d']
    err = np.linalg.norm(q_d - q_true, axis=1)
    after = t >= AFTER
    hold = t >= HOLD
    out = {'rms_q': float(np.sqrt(np.mean(err ** 2))),
           'rms_q_after5': float(np.sqrt(np.mean(err[after] ** 2))) if after.any() else math.nan,
           'max_q_after5': float(err[after].max()) if after.any() else math.nan}
    # plug error at P2: the plant's true plug (true kinematics, true q) against the reference plug
    if hold.any():
        true_plug = plant.true_robot.end_effector_poses(q_true[hold])[:, :3]
        ref_plug = nominal.end_effector_poses(q_d[hold])[:, :3]
        seen_plug = nominal.end_effector_poses(a['q'][hold])[:, :3]
        out['plug_error_mm'] = float(np.mean(np.linalg.norm(true_plug - ref_plug, axis=1)) * 1e3)
        out['plug_error_nominal_fk_mm'] = float(np.mean(np.linalg.norm(seen_plug - ref_plug, axis=1)) * 1e3)
    else:
        out['plug_error_mm'] = out['plug_error_nominal_fk_mm'] = math.nan
    tau, tau_true = a['tau0'], a['tau0_true']
    out.update(tension_min=float(tau.min()), tension_max=float(tau.max()),
               below_min_samples=int(np.sum(tau.min(axis=1) < TENSION_MIN)),
               over_max_samples=int(np.sum(tau.max(axis=1) > TENSION_MAX)),
               slack_samples=int(np.sum(np.any(tau_true <= 0.0, axis=1))),
               mean_total_tension=float(np.mean(tau.sum(axis=1))))
    names = rec.high_state_names
    high = a['high_state']
    out['infeasible_cycles'] = int(np.sum(high[:, names.index('status')] != 0))
    last = rec.drive_state[-1]                    # the drives' counters at the end of the run
    out['trips'] = int(last[rec.drive_state_names.index('trips')])
    out['stale_holds'] = int(last[rec.drive_state_names.index('stale_events')])
    # theory checks: ||eta|| = ||(J_hat - J) tau0|| (the controllers' J from the measured q at the
    # nominal mu; the plant's J(q, q') from its truth) against rho / zeta_hat
    idx = np.arange(0, len(t), ETA_STRIDE)
    eta = np.empty(idx.size)
    for i, k in enumerate(idx):
        J_hat = nominal.structure_matrix(a['q'][k])
        J = plant.structure_matrix(q_true[k], a['dq_true'][k])
        eta[i] = float(np.linalg.norm((J_hat - J) @ tau_true[k]))
    out.update(eta_mean=float(eta.mean()), eta_p90=float(np.quantile(eta, 0.9)), eta_max=float(eta.max()))
    if 'rho' in names:
        rho = high[idx, names.index('rho')]
        out['eta_above_rho'] = float(np.mean(eta > rho))
    if 'zeta_hat' in names:
        zeta = high[idx, names.index('zeta_hat')]
        out['zeta_hat_mean'] = float(zeta.mean())
        out['eta_above_zeta_hat'] = float(np.mean(eta > zeta))
    return out


def cost(row: dict) -> float:
    """The tuning objective of one run: RMS ||q~|| [rad] plus penalties (the same for every law):
    0.1 for any sample below 20 N or above 800 N, 0.1 for a slack cable, 0.1 for any
    infeasible cycle, 1 for a drive trip, 1 for a failed run."""
    if row.get('failed'):
        return 1.0 + 1.0
    c = row['rms_q']
    if not math.isfinite(c):
        return 2.0
    c += 0.1 * (row['below_min_samples'] > 0 or row['over_max_samples'] > 0)
    c += 0.1 * (row['slack_samples'] > 0)
    c += 0.1 * (row['infeasible_cycles'] > 0)
    c += 1.0 * (row['trips'] > 0)
    return float(c)


# ---------------------------------------------------------------------- execution
def _init_worker(files: CampaignFiles, ready=None) -> None:
    worker_context(files)
    if ready is not None:
        # every worker has built its models before any run starts, so the runs spread over all
        # of them from the first (a worker that was slower to start would otherwise find the
        # queue already drained by the other)
        ready.wait(timeout=600)


class NoWorkers(RuntimeError):
    """A Dask scheduler with no worker connected to it within the stated time."""


def connect_scheduler(address: str, worker_timeout: float = 60.0, connect_timeout: float = 10.0, say=print):
    """A Dask client of the scheduler at ``address`` with at least one worker.

    A scheduler takes tasks with no worker connected and keeps them queued for ever (seen:
    silent for 5 minutes at 0 of 10 runs).  So: refuse at once if there is no scheduler
    (``connect_timeout``), say at once if it has no worker, and give up (:class:`NoWorkers`)
    if none connects within ``worker_timeout`` seconds."""
    from distributed import Client
    try:
        client = Client(address, timeout=connect_timeout)
    except (OSError, TimeoutError) as exc:
        raise NoWorkers(f'no Dask scheduler answers at {address} within {connect_timeout:.0f} s ({exc})') from None
    if not client.scheduler_info().get('workers'):
        say(f'no Dask worker is connected to {address}: waiting up to {worker_timeout:.0f} s for one '
            f'(start one with: dask worker {address})')
        try:
            client.wait_for_workers(1, timeout=worker_timeout)
        except TimeoutError:
            client.close()
            raise NoWorkers(f'no Dask worker connected to {address} within {worker_timeout:.0f} s: '
                            'nothing was run') from None
    return client


def run_tasks(files: CampaignFiles, tasks: list[Task], workers: int = 2, backend: str = 'processes',
              scheduler: str | None = None, progress: bool = True, client=None,
              worker_timeout: float = 60.0) -> list[dict]:
    """Run every task; rows in task order whatever the completion order.  With a Dask
    ``scheduler`` address, :class:`NoWorkers` if no worker connects within ``worker_timeout``."""
    tasks = list(tasks)
    rows: list = [None] * len(tasks)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(tasks), unit='run', smoothing=0.05)
    try:
        if backend == 'serial' or (backend == 'processes' and workers <= 1):
            for i, task in enumerate(tasks):
                rows[i] = run_task(files, task)
                if bar:
                    bar.update()
        elif backend == 'processes':
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor, as_completed
            ctx = multiprocessing.get_context('spawn')
            # the pool starts a worker per submitted task up to `workers`: this many will start
            ready = ctx.Barrier(max(1, min(workers, len(tasks))))
            with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init_worker,
                                     initargs=(files, ready)) as pool:
                futures = {pool.submit(run_task, files, task): i for i, task in enumerate(tasks)}
                for future in as_completed(futures):
                    rows[futures[future]] = future.result()
                    if bar:
                        bar.update()
        elif backend == 'dask':
            from distributed import Client, LocalCluster, as_completed
            own = client is None
            cluster = None
            if own:
                if scheduler:
                    client = connect_scheduler(scheduler, worker_timeout)
                else:
                    import dask
                    # Each of these takes the interpreter lock from the task's thread: the
                    # statistical profiler (every 10 ms), the event loop's tick (20 ms), the
                    # memory and system monitors (0.1 s, 0.5 s).  Off / relaxed, a run took
                    # 0.99-1.03 s on a worker against 1.16 s with the defaults (60-run medians,
                    # bench/RESULTS.md); a run's memory is small and steady.
                    with dask.config.set({'distributed.worker.profile.enabled': False,
                                          'distributed.admin.tick.interval': '1s',
                                          'distributed.admin.system-monitor.interval': '5s',
                                          'distributed.worker.memory.monitor-interval': '2s'}):
                        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                               dashboard_address=None)
                    client = Client(cluster)
            try:
                futures = client.map(run_task, [files] * len(tasks), tasks, pure=False)
                index = {f.key: i for i, f in enumerate(futures)}
                for future in as_completed(futures):
                    rows[index[future.key]] = future.result()
                    if bar:
                        bar.update()
            finally:
                if own:
                    client.close()
                    if cluster is not None:
                        cluster.close()
        else:
            raise ValueError(f"backend must be 'serial', 'processes' or 'dask', got {backend!r}")
    finally:
        if bar:
            bar.close()
    return rows


def write_csv(rows: list[dict], path: Path) -> Path:
    """One row per run; the union of the rows' columns (a failed run has fewer)."""
    import csv
    columns: list = []
    for row in rows:
        for key in row:
            if key not in columns and key != 'traceback':
                columns.append(key)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, 'w', newline='') as fh:
        writer = csv.DictWriter(fh, columns, extrasaction='ignore')
        writer.writeheader()
        for row in rows:
            writer.writerow(row)
    return path


def read_csv(path: Path) -> list[dict]:
    import csv
    rows = []
    with open(path) as fh:
        for row in csv.DictReader(fh):
            out = {}
            for k, v in row.items():
                if k in ('law', 'tag', 'error'):
                    out[k] = v
                else:
                    try:
                        out[k] = float(v) if v != '' else math.nan
                    except ValueError:
                        out[k] = v
            rows.append(out)
    return rows
