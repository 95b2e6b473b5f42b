"""The tuned gains (bench/campaign/tuned_gains.yaml) on the *default* plant, config/plant.yaml,
with its capstan friction of fixed direction and with the sliding direction of the
uncertainty set: does what the campaign tuned carry over?  Headless, the experiment's own
start and loop; one line per run, stored in bench/campaign/default_plant.csv (docs/CAMPAIGN.md quotes
it; test/study/test_campaign_doc.py checks the quote).

    .venv/bin/python bench/campaign/default_plant.py [--laws theorem1 pid]
"""
from __future__ import annotations

import argparse
import copy
import sys
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from cdsm_core.sim import experiment  # noqa: E402
from cdsm_core.study.campaign import metrics, write_csv  # noqa: E402
from cdsm_core.sim.plant import Plant  # noqa: E402

OUT = ROOT / 'bench' / 'campaign' / 'default_plant.csv'


def trip_time(rec) -> float:
    """Seconds from the start to the first sample after which the drives count a trip (nan: none)."""
    trips = np.asarray(rec.drive('trips'), float)
    t = np.asarray(rec.arrays()['t'], float)
    hit = np.flatnonzero(trips > 0)
    return float(t[hit[0]] - t[0]) if hit.size else float('nan')


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--laws', nargs='+', default=['theorem1', 'pid'])
    parser.add_argument('--out', default=str(OUT))
    args = parser.parse_args()
    files = experiment.ExperimentFiles(*(ROOT / 'config' / name for name in (
        'robot.yaml', 'experiment.yaml', 'controllers.yaml', 'plant.yaml')))
    setup = experiment.ExperimentSetup.load(files)
    tuned = yaml.safe_load((ROOT / 'bench' / 'campaign' / 'tuned_gains.yaml').read_text())
    rows = []
    for law in args.laws:
        for direction in ('fixed', 'sliding'):
            plant_data = copy.deepcopy(setup.plant_data)
            plant_data['plant']['truth']['capstan_direction'] = direction
            plant = Plant.from_config(setup.robot_data, plant_data, plant_path=files.plant, nominal=setup.robot)
            rec = experiment.run_law(law, setup, plant=plant, high_section=tuned[law]['section'], truth=True,
                                     poses=False)
            m = metrics(rec, plant, setup.robot)
            rows.append({'law': law, 'capstan_direction': direction, 'rms_q': m['rms_q'],
                         'tension_max': m['tension_max'], 'trips': m['trips'], 'trip_time': trip_time(rec)})
            print(f'{law:10s} capstan {direction:8s} RMS ||q~|| {m["rms_q"]:.4f} rad, max tension '
                  f'{m["tension_max"]:.0f} N, trips {m["trips"]}, first trip at {rows[-1]["trip_time"]:.2f} s',
                  flush=True)
    write_csv(rows, Path(args.out))
    print(f'wrote {args.out}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
