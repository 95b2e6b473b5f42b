"""`cdsm sim` reads each config file once and builds the controllers' robot once, and hands
them down to every law's run (with the plant's own, perturbed, robot: two in all)."""
from pathlib import Path

import yaml

from cdsm_core.cli import main
from cdsm_core.model import robot as robot_module

CONFIG = Path(__file__).resolve().parents[2] / 'config'


def test_cdsm_sim_reads_each_file_once_and_builds_the_robot_once(tmp_path, monkeypatch):
    opened, built = [], []
    real_load, real_init = yaml.load, robot_module.Robot.__init__

    def counting_load(stream, *args, **kwargs):
        if Path(getattr(stream, 'name', '')).parent == CONFIG:     # not the bags' metadata.yaml
            opened.append(Path(stream.name).name)
        return real_load(stream, *args, **kwargs)

    def counting_init(self, *args, **kwargs):
        built.append(self)
        real_init(self, *args, **kwargs)

    monkeypatch.setattr(yaml, 'load', counting_load)
    monkeypatch.setattr(robot_module.Robot, '__init__', counting_init)
    assert main(['sim', '--law', 'all', '--duration', '0.02', '--out', str(tmp_path)]) == 0
    assert sorted(opened) == ['controllers.yaml', 'experiment.yaml', 'plant.yaml', 'robot.yaml']
    assert len(built) == 1 + 3                  # the nominal model; one plant truth per law
