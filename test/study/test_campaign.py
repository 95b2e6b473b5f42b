"""The campaign: uncertainty config checks, realisations by seed, disjoint seed sets, the
same numbers for 1 and 2 workers (processes and Dask), failed runs recorded, paired stats."""
import copy
from pathlib import Path

import numpy as np
import pytest

from cdsm_core.config import ConfigError, load_yaml
from cdsm_core.model.robot_file import robot_from_dict
from cdsm_core.study.campaign import CampaignFiles, Task, cost, read_csv, run_task, run_tasks
from cdsm_core.study.campaign_report import BOOTSTRAP, paired
from cdsm_core.sim.plant import Plant
from cdsm_core.sim.uncertainty import draw, load_uncertainty

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / 'config'
UNCERTAINTY = CONFIG / 'uncertainty.yaml'
FILES = CampaignFiles(*(str(CONFIG / f'{name}.yaml') for name in
                        ('robot', 'experiment', 'controllers', 'plant', 'uncertainty')))
KEYS = ('rms_q', 'rms_q_after5', 'tension_min', 'tension_max', 'mean_total_tension', 'eta_mean', 'trips')


def with_change(path, value):
    data = load_yaml(UNCERTAINTY)
    node = data['uncertainty']
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return data


@pytest.mark.parametrize('path, value, words', [
    (('links', 'mass_factor'), [1.2, 0.8], ['uncertainty.links.mass_factor', 'reversed']),
    (('links', 'payload_mass'), [-0.5, 1.0], ['uncertainty.links.payload_mass', 'non-physical']),
    (('cables', 'stiffness'), [0.0, 1.0e5], ['uncertainty.cables.stiffness', 'positive']),
    (('cables', 'capstan_friction'), [], ['uncertainty.cables.capstan_friction']),
    (('loop', 'loss'), [0.0, 1.0], ['uncertainty.loop.loss', 'non-physical']),
    (('initial_offset',), [0.3, 0.1], ['uncertainty.initial_offset', 'reversed']),
    (('seeds', 'held_out'), {'start': 500, 'count': 1000}, ['uncertainty.seeds.held_out', 'overlap']),
])
def test_bad_uncertainty_range_names_the_field(path, value, words):
    with pytest.raises(ConfigError) as info:
        load_uncertainty(UNCERTAINTY, with_change(path, value))
    for word in words:
        assert word in str(info.value)


def test_training_and_held_out_seeds_are_disjoint():
    seeds = load_uncertainty(UNCERTAINTY).seeds
    training, held_out = set(seeds.training.seeds), set(seeds.held_out.seeds)
    assert len(training) >= 200 and len(held_out) >= 200
    assert not training & held_out


@pytest.fixture(scope='module')
def nominal_data():
    robot_data, plant_data = load_yaml(CONFIG / 'robot.yaml'), load_yaml(CONFIG / 'plant.yaml')
    return robot_data, plant_data, robot_from_dict(robot_data, 'nominal')


def test_realisations_by_seed(nominal_data):
    """Same seed, same realisation; another seed, another; ranges respected; the true plug
    pose differs from the nominal kinematics (the joint offsets make the plug error real)."""
    robot_data, plant_data, nominal = nominal_data
    settings = load_uncertainty(UNCERTAINTY)
    a, b, c = (draw(settings, s, robot_data, plant_data) for s in (7, 7, 8))
    assert a.robot_data == b.robot_data and a.plant_data == b.plant_data
    assert a.robot_data != c.robot_data and a.drawn != c.drawn
    assert robot_data == load_yaml(CONFIG / 'robot.yaml')          # the nominal data untouched
    lo, hi = settings.cables.capstan_friction
    assert lo <= a.drawn['capstan_friction'] <= hi
    truth = a.plant_data['plant']['truth']
    assert truth['capstan_direction'] == 'sliding'
    assert all(2.0e4 <= k <= 1.0e5 for k in truth['cable_stiffness'])
    plant = Plant.from_config(a.robot_data, a.plant_data, nominal=nominal)
    q = np.array([0.3, -0.4, 0.2])
    offset = np.linalg.norm(plant.true_robot.end_effector_poses(q)[0, :3] - nominal.end_effector_poses(q)[0, :3])
    assert 1e-4 < offset < 1e-2
    assert not np.allclose(plant.true_robot.parameters()[:12], nominal.parameters()[:12])   # the inertial ones


def test_calibration_errors_come_from_a_stream_of_their_own_and_reach_the_plant(nominal_data):
    """With the calibration section every other draw of a seed is what it was without it;
    each calibration error lies in its range and is in the plant the realisation builds."""
    robot_data, plant_data, nominal = nominal_data
    data = load_yaml(UNCERTAINTY)
    with_cal = load_uncertainty(UNCERTAINTY, data)
    bare = copy.deepcopy(data)
    del bare['uncertainty']['calibration']
    without = load_uncertainty(UNCERTAINTY, bare)
    assert without.calibration is None and with_cal.calibration is not None
    a, b = draw(with_cal, 11, robot_data, plant_data), draw(without, 11, robot_data, plant_data)
    assert a.robot_data == b.robot_data
    ta, tb = a.plant_data['plant']['truth'], b.plant_data['plant']['truth']
    sa, sb = a.plant_data['plant']['sensors'], b.plant_data['plant']['sensors']
    assert {k: v for k, v in ta.items() if k not in ('torque_constant', 'screw_lead')} == tb
    assert {k: {f: x for f, x in v.items() if f not in ('bias', 'scale', 'zero_offset')} for k, v in sa.items()} == sb
    assert {k: v for k, v in a.drawn.items() if k in b.drawn} == b.drawn
    c = with_cal.calibration
    checks = ((sa['load_cell']['bias'], c.load_cell_bias), (sa['load_cell']['scale'], c.load_cell_scale),
              (ta['torque_constant'], c.torque_constant), (sa['joint_encoder']['zero_offset'], c.encoder_zero_offset),
              (np.array(ta['screw_lead']) / np.asarray(robot_data['drive']['lead'], float), c.screw_lead_factor))
    for values, (lo, hi) in checks:
        assert np.all((lo <= np.asarray(values)) & (np.asarray(values) <= hi)) and np.ptp(values) > 0
    plant = Plant.from_config(a.robot_data, a.plant_data, nominal=nominal)
    np.testing.assert_array_equal(plant.torque_constant, ta['torque_constant'])
    np.testing.assert_array_equal(plant.lead, ta['screw_lead'])


def short_tasks():
    return [Task(law, seed, duration=0.4) for law, seed in
            (('theorem1', 0), ('pid', 1), ('theorem2', 2), ('pd_gravity', 3))]


def numbers(rows):
    """The rows' figures (NaN, e.g. 'after 5 s' of a short run, as None so that it compares equal)."""
    return [(r['law'], r['seed'], r['failed'], *(None if r[k] != r[k] else r[k] for k in KEYS)) for r in rows]


def test_same_numbers_for_one_and_two_workers():
    """Each run depends only on (law, seed, gains): serial, 2 local processes and a 2-worker
    Dask LocalCluster give identical rows (bit for bit), in task order."""
    tasks = short_tasks()
    serial = run_tasks(FILES, tasks, workers=1, backend='serial', progress=False)
    two = run_tasks(FILES, tasks, workers=2, backend='processes', progress=False)
    dask = run_tasks(FILES, tasks, workers=2, backend='dask', progress=False)
    assert not any(r['failed'] for r in serial), [r['error'] for r in serial]
    assert numbers(serial) == numbers(two) == numbers(dask)
    assert len({r['pid'] for r in two}) == 2                      # both workers really ran


def test_a_crashing_run_is_recorded_as_failed_with_its_seed():
    from cdsm_core.control import registry
    bad = copy.deepcopy(registry.load_section(FILES.controllers, 'theorem1'))
    bad['K_D'] = [1.0, 2.0]                                       # wrong length: the build raises
    row = run_task(FILES, Task('theorem1', 12345, bad, duration=0.2))
    assert row['failed'] == 1 and row['seed'] == 12345 and row['law'] == 'theorem1'
    assert 'K_D' in row['error']
    assert cost(row) >= 1.0


def test_paired_statistics_on_known_differences():
    """A better than B by 0.1 on 90 of 100 seeds, worse by 0.05 on 10."""
    rows = []
    for seed in range(100):
        b = 1.0 + 0.01 * seed
        a = b - 0.1 if seed % 10 else b + 0.05
        rows += [{'law': 'A', 'seed': seed, 'failed': 0, 'rms_q': a},
                 {'law': 'B', 'seed': seed, 'failed': 0, 'rms_q': b}]
    rows.append({'law': 'A', 'seed': 999, 'failed': 0, 'rms_q': 0.0})   # no partner: left out
    n, median, (lo, hi), win = paired(rows, 'A', 'B')
    assert n == 100 and win == pytest.approx(0.9)
    assert median == pytest.approx(-0.1)


def test_the_bootstrap_interval_is_the_exact_one_of_the_median():
    """Differences with a known bootstrap distribution: for n (odd) distinct values d_(1) <
    ... < d_(n), the resampled median is <= d_(k) exactly when at least (n + 1)/2 of n draws
    are, so P = P(Binomial(n, k/n) >= (n + 1)/2); the 95 % percentile interval is the
    2.5 % and 97.5 % points of that distribution.  Each bound's exact level must bracket
    2.5 % / 97.5 % to within 3 sigma of the Monte Carlo error of BOOTSTRAP resamples; a 90 %
    or 99 % interval, or swapped bounds, fail."""
    from scipy.stats import binom
    n = 401
    d = np.sort(np.random.default_rng(7).normal(0.0, 1.0, n))
    order = np.random.default_rng(8).permutation(n)
    rows = []
    for seed, i in enumerate(order):
        rows += [{'law': 'A', 'seed': seed, 'failed': 0, 'rms_q': 1.0 + d[i]},
                 {'law': 'B', 'seed': seed, 'failed': 0, 'rms_q': 1.0}]
    count, median, (lo, hi), win = paired(rows, 'A', 'B')
    assert count == n and median == pytest.approx(d[n // 2]) and win == pytest.approx(np.mean(d < 0))
    cdf = binom.sf((n + 1) // 2 - 1, n, np.arange(1, n + 1) / n)    # P(median* <= d_(k)), k = 1..n

    tol = 3 * np.sqrt(0.025 * 0.975 / BOOTSTRAP)     # 3 sigma of a Monte Carlo quantile's level

    def level_bracket(x):               # the exact CDF just below and at x (x is one of the d_(k))
        k = int(np.clip(np.searchsorted(d, x, side='right') - 1, 0, n - 1))
        return (cdf[k - 1] if k > 0 else 0.0) - tol, cdf[k] + tol
    low, high = level_bracket(lo), level_bracket(hi)
    assert low[0] <= 0.025 <= low[1] and high[0] <= 0.975 <= high[1], (low, high)
    for level in (0.90, 0.99):          # the test tells the level apart
        assert not (low[0] <= (1 - level) / 2 <= low[1] and high[0] <= (1 + level) / 2 <= high[1])
    assert lo < median < hi


def test_a_crashed_tuning_run_keeps_its_seed_with_the_trial(tmp_path):
    """A run that raised inside a tuning trial costs the failure penalty and its seed stays
    with the trial (the trials CSV exports it), never dropped."""
    from cdsm_core.control import registry
    from cdsm_core.study import tuning
    crash = 7

    def run_batch(tasks):
        return [{'law': t.law, 'seed': t.seed, 'failed': int(t.seed == crash), 'rms_q': 0.05,
                 'below_min_samples': 0, 'over_max_samples': 0, 'slack_samples': 0,
                 'infeasible_cycles': 0, 'trips': 0} for t in tasks]

    base = registry.load_section(FILES.controllers, 'pid')
    study = tuning.tune_law('pid', base, [3, crash, 11], run_batch, trials=2,
                            storage=f'sqlite:///{tmp_path / "t.db"}', chunk=2)
    for trial in study.trials:
        assert trial.user_attrs['failed_seeds'] == [crash]
        assert trial.user_attrs['runs'] == 3
    # the multipliers scale the section the study started from, also once the controllers
    # file holds the tuned gains (after --stage adopt)
    adopted = tuning.best_section('pid', base, study)
    assert tuning.best_section('pid', adopted, study) == adopted
    again = tuning.tune_law('pid', adopted, [3, crash, 11], run_batch, trials=2,
                            storage=f'sqlite:///{tmp_path / "t.db"}', chunk=2)
    assert again.user_attrs['base_section'] == base


def test_adopting_tuned_gains_writes_them_into_the_config_and_keeps_its_comments():
    """cdsm campaign --stage adopt: the controllers file then parses to the tuned sections (to
    4 significant digits) and every law builds from it; untuned values and comments unchanged."""
    import yaml
    from cdsm_core.control import registry
    from cdsm_core.model.robot_file import load_robot
    from cdsm_core.study import tuning
    text = Path(FILES.controllers).read_text()
    tuned = {}
    for law, multipliers in (('theorem2', {'K_D': 2.0, 'K_pi': 4.0, 'zeta_max': 0.5}),
                             ('pid', {'K_I': 0.5})):
        base = registry.load_section(FILES.controllers, law)
        tuned[law] = {'section': tuning.apply(base, multipliers), 'multipliers': multipliers, 'trial': 3}
    adopted = tuning.adopt(text, tuned)
    assert tuning.adopt(adopted, tuned) == adopted                 # idempotent
    before, after = yaml.safe_load(text), yaml.safe_load(adopted)
    for law, entry in tuned.items():
        for key, value in after[law].items():
            expected = entry['section'][key] if key in entry['section'] else before[law][key]
            if key in (*entry['multipliers'], 'zeta_hat0'):
                np.testing.assert_allclose(value, expected, rtol=5e-4)
            else:
                assert value == before[law][key], (law, key)
    assert after['theorem2']['K_pi'][0] == pytest.approx(before['theorem2']['K_pi'][0] / 4.0)
    assert after['theorem1'] == before['theorem1']                 # untuned laws untouched
    kept = [line for line in text.splitlines() if line.lstrip().startswith('#')]
    assert all(line in adopted.splitlines() for line in kept)      # every comment kept
    assert '# tuned: K_pi / 4' in adopted
    path = Path(FILES.controllers).parent
    robot = load_robot(path / 'robot.yaml')
    for law in tuned:
        registry.make(law, robot, FILES.controllers, registry.HIGH, data=after)


def test_tuning_table_says_what_the_second_half_of_the_budget_gained(tmp_path):
    """Four trials of 10 runs with values 5, 4, 3, 2 (one pruned at 3 runs between): best 2
    found at run 43; after half the runs (21.5) the best was 4: the second half gained 50 %."""
    import optuna
    from cdsm_core.study.campaign_report import tuning_table
    storage = f'sqlite:///{tmp_path / "t.db"}'
    study = optuna.create_study(study_name='law', storage=storage)
    for value in (5.0, 4.0, None, 3.0, 2.0):
        trial = study.ask()
        trial.set_user_attr('runs', 3 if value is None else 10)
        if value is None:
            study.tell(trial, state=optuna.trial.TrialState.PRUNED)
        else:
            study.tell(trial, value)
    row = tuning_table(tmp_path / 't.db').splitlines()[-1]
    assert row == '| `law` | 5 (1) | 43 | 2.0000 | 43 | 4.0000 | 50.0 % |', row


# ---------------------------------------------------------------------- a Dask scheduler of the user's
def _free_port() -> int:
    import socket
    with socket.socket() as sock:
        sock.bind(('127.0.0.1', 0))
        return sock.getsockname()[1]


def _dask(*args):
    """A Dask command of the venv (`dask scheduler`, `dask worker`), as a user starts it."""
    import shutil
    import subprocess
    import sys
    exe = Path(sys.executable).with_name('dask')
    cmd = [str(exe)] if exe.exists() else [shutil.which('dask')]
    return subprocess.Popen(cmd + list(args), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _campaign(address, out, timeout):
    import subprocess
    import sys
    root = Path(__file__).resolve().parents[2]
    return subprocess.run([sys.executable, '-m', 'cdsm_core.cli', 'campaign', '--stage', 'evaluate',
                           '--law', 'pid', '--runs', '2', '--backend', 'dask', '--scheduler', address,
                           '--worker-timeout', str(timeout), '--out', str(out),
                           '--protocol', str(root / 'bench' / 'campaign' / 'protocol.md')],
                          cwd=root, capture_output=True, text=True, timeout=300)


def test_a_scheduler_without_workers_is_named_at_once_and_given_up_on_then_a_worker_runs_it(tmp_path):
    import time
    port = _free_port()
    address = f'tcp://127.0.0.1:{port}'
    scheduler = _dask('scheduler', '--host', '127.0.0.1', '--port', str(port), '--no-dashboard')
    worker = None
    try:
        started = time.monotonic()
        result = _campaign(address, tmp_path / 'none', 3)
        assert result.returncode == 3, result.stdout + result.stderr
        assert f'no Dask worker is connected to {address}: waiting up to 3 s' in result.stdout
        assert 'no Dask worker connected' in result.stderr and 'nothing was run' in result.stderr
        assert not (tmp_path / 'none' / 'results.csv').exists()
        assert time.monotonic() - started < 120
        worker = _dask('worker', address, '--nworkers', '1', '--nthreads', '1', '--no-dashboard')
        result = _campaign(address, tmp_path / 'one', 120)
        assert result.returncode == 0, result.stdout + result.stderr
        rows = read_csv(tmp_path / 'one' / 'results.csv')
        assert [row['law'] for row in rows] == ['pid', 'pid'] and not any(row['failed'] for row in rows)
    finally:
        for proc in (worker, scheduler):
            if proc is not None:
                proc.terminate()
                try:
                    proc.wait(10)
                except Exception:  # noqa: BLE001
                    proc.kill()
