"""The one list of control laws: name -> level, class, config section.

Everything that names a law reads it from here: the headless experiment
(cdsm_core/sim/experiment.py), ``cdsm sim --law`` (cdsm_core/cli.py), ``cdsm run --law``
(cdsm_ros/bringup.py) and the ``law`` parameter of both controller nodes
(cdsm_ros/high_level_controller.py, low_level_controller.py).  Adding a law is one class
implementing cdsm_core/control/interface.py's Controller, one line in :data:`LAWS`, and its
section in config/controllers.yaml.

The classes are named by import path and imported only when a law is built, so the CLI
and the bring-up read this list without loading the controllers (Pinocchio, the QP solver).
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path

from cdsm_core.config import ConfigError, load_yaml

HIGH, LOW = 'high', 'low'     # the two levels of the cascade (cdsm_core/control/interface.py)


@dataclass(frozen=True)
class Law:
    name: str             # what --law and the nodes' `law` parameter take
    level: str            # HIGH: joint torque + tension distribution; LOW: motor torques
    target: str           # 'module:Class', a Controller of that level
    section: str          # its section in config/controllers.yaml
    comparison: bool      # one of the paper's compared laws (section 6.2): run by `--law all`

    def controller_class(self) -> type:
        module, _, name = self.target.partition(':')
        return getattr(importlib.import_module(module), name)


LAWS: dict[str, Law] = {law.name: law for law in (
    Law('theorem1', HIGH, 'cdsm_core.control.adaptive:Theorem1Controller', 'theorem1', True),
    Law('theorem2', HIGH, 'cdsm_core.control.adaptive:Theorem2Controller', 'theorem2', True),
    Law('pid', HIGH, 'cdsm_core.control.pid:PIDController', 'pid', True),
    Law('pd_gravity', HIGH, 'cdsm_core.control.pd_gravity:PDGravityController', 'pd_gravity', False),
    # the campaign's ablations (cdsm_core/study/campaign.py): Theorem 1 with fixed parameters (Slotine-Li, K_pi^-1 = 0), and without its robust term
    Law('theorem1_fixed', HIGH, 'cdsm_core.control.adaptive:Theorem1Controller', 'theorem1_fixed', False),
    Law('theorem1_no_robust', HIGH, 'cdsm_core.control.adaptive:Theorem1Controller', 'theorem1_no_robust', False),
    Law('theorem3', LOW, 'cdsm_core.control.low_level:TensionController', 'low_level', True),
)}


#: the law each level runs unless told otherwise (the nodes' `law` parameter, the experiment's low level)
DEFAULTS = {HIGH: 'theorem1', LOW: 'theorem3'}


def names(level: str, comparison_only: bool = False) -> tuple[str, ...]:
    """The laws of one level, in registry order (``comparison_only``: those `--law all` runs)."""
    if level not in (HIGH, LOW):
        raise ValueError(f'level must be {HIGH!r} or {LOW!r}, got {level!r}')
    return tuple(law.name for law in LAWS.values()
                 if law.level == level and (law.comparison or not comparison_only))


def get(name: str, level: str | None = None) -> Law:
    """The registered law ``name`` (of ``level``, if given), or ValueError listing the choices."""
    law = LAWS.get(name)
    if law is None or (level is not None and law.level != level):
        choices = names(level) if level is not None else tuple(LAWS)
        which = f'{level}-level law' if level is not None else 'law'
        raise ValueError(f'unknown {which} {name!r}; expected one of {", ".join(choices)}')
    return law


def load_section(path, name: str, data: dict | None = None) -> dict:
    """The config section of law ``name`` in a controllers.yaml, as a new dict (``data``:
    the file already read, else it is read here).

    A high-level law gets the file's top-level ``tension_distribution`` unless its section
    has its own."""
    law = get(name)
    data = load_yaml(path) if data is None else data
    if law.section not in data:
        raise ConfigError(law.section, 'missing required section', path)
    section = data[law.section]
    if not isinstance(section, dict):
        raise ConfigError(law.section, 'must be a mapping', path)
    section = dict(section)
    if law.level == HIGH and 'tension_distribution' in data and 'tension_distribution' not in section:
        section['tension_distribution'] = data['tension_distribution']
    return section


def make(name: str, robot, path: str | Path, level: str | None = None, section: dict | None = None,
         data: dict | None = None):
    """Build law ``name`` for ``robot`` from its section of the controllers.yaml at ``path``
    (``data``: that file already read; or from ``section``, e.g. a modified copy of
    :func:`load_section`; ``path`` then only names the file in errors).  ConfigError names
    the file and the field."""
    law = get(name, level)
    if section is None:
        section = load_section(path, name, data)
    return law.controller_class().from_config(robot, section, path, prefix=law.section)
