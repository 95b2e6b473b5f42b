"""Reading and validating YAML configuration.

Every problem in a config file raises one :class:`ConfigError` that names the
file and the dotted path of the field (``robot.links[1].mass``), before any
object is built and long before anything moves.
"""
from __future__ import annotations

import math
import re
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml


class ConfigError(ValueError):
    """A configuration file is missing a field or holds an invalid value."""

    def __init__(self, field: str, message: str, path: str | Path | None = None):
        self.field = field
        self.path = str(path) if path is not None else '<dict>'
        super().__init__(f'{self.path}: {field}: {message}')


PACKAGE = 'cdsm_ros'                                  # the ament package that ships config/
PACKAGE_ROOT = Path(__file__).resolve().parents[1]    # a checkout, or site-packages when installed


def config_candidates(name: str) -> list[Path]:
    """Where ``config/<name>`` may be, in order: the checkout this code runs from (if it runs
    from one: an older install must not shadow the configs of the code being run), then
    ``share/cdsm_ros/config`` of this environment's prefix (where a pip install puts it)."""
    here = [PACKAGE_ROOT / 'config' / name] if (PACKAGE_ROOT / 'package.xml').is_file() else []
    return here + [Path(sys.prefix) / 'share' / PACKAGE / 'config' / name]


def config_file(name: str, candidates: list[Path] | None = None) -> Path:
    """The first of ``candidates`` (default :func:`config_candidates`) that exists, else the
    last (so an error names where the file was expected)."""
    candidates = config_candidates(name) if candidates is None else candidates
    return next((c for c in candidates if c.is_file()), candidates[-1])


class _Loader(yaml.SafeLoader):
    """SafeLoader that also reads 5.0e4 and 1e-3 as floats (YAML 1.2 style, as ROS does)."""


_Loader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'''^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                  |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                  |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                  |[-+]?\.(?:inf|Inf|INF)
                  |\.(?:nan|NaN|NAN))$''', re.X),
    list('-+0123456789.'))


def load_yaml(path: str | Path) -> dict:
    path = Path(path)
    try:
        with open(path, encoding='utf-8') as stream:
            data = yaml.load(stream, Loader=_Loader)
    except FileNotFoundError:
        raise ConfigError('<file>', 'file not found', path) from None
    except yaml.YAMLError as exc:
        raise ConfigError('<file>', f'not valid YAML: {exc}', path) from None
    if not isinstance(data, dict):
        raise ConfigError('<root>', 'the top level must be a mapping', path)
    return data


class Fields:
    """Typed accessors over a nested mapping that report errors by field path."""

    def __init__(self, data: dict, path: str | Path | None, prefix: str = ''):
        if not isinstance(data, dict):
            raise ConfigError(prefix or '<root>', 'must be a mapping', path)
        self.data = data
        self.path = path
        self.prefix = prefix

    def _name(self, key: str) -> str:
        return f'{self.prefix}.{key}' if self.prefix else key

    def error(self, key: str, message: str) -> ConfigError:
        return ConfigError(self._name(key), message, self.path)

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: Any = ...) -> Any:
        if key not in self.data:
            if default is ...:
                raise self.error(key, 'missing required field')
            return default
        return self.data[key]

    def section(self, key: str, default: Any = ...) -> 'Fields':
        value = self.raw(key, default)
        if not isinstance(value, dict):
            raise self.error(key, 'must be a mapping')
        return Fields(value, self.path, self._name(key))

    def sections(self, key: str, min_len: int = 0) -> list['Fields']:
        value = self.raw(key)
        if not isinstance(value, list):
            raise self.error(key, 'must be a list')
        if len(value) < min_len:
            raise self.error(key, f'needs at least {min_len} entries, has {len(value)}')
        return [Fields(item, self.path, f'{self._name(key)}[{i}]') for i, item in enumerate(value)]

    def number(self, key: str, default: Any = ..., *, positive: bool = False,
               nonnegative: bool = False) -> float:
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(key, f'must be a number, got {value!r}')
        value = float(value)
        if not math.isfinite(value):
            raise self.error(key, f'must be finite, got {value}')
        if positive and value <= 0.0:
            raise self.error(key, f'must be positive, got {value}')
        if nonnegative and value < 0.0:
            raise self.error(key, f'must be non-negative, got {value}')
        return value

    def integer(self, key: str, default: Any = ..., *, minimum: int | None = None) -> int:
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f'must be an integer, got {value!r}')
        if minimum is not None and value < minimum:
            raise self.error(key, f'must be >= {minimum}, got {value}')
        return value

    def string(self, key: str, default: Any = ..., choices: tuple[str, ...] | None = None) -> str:
        value = self.raw(key, default)
        if not isinstance(value, str):
            raise self.error(key, f'must be a string, got {value!r}')
        if choices is not None and value not in choices:
            raise self.error(key, f'must be one of {", ".join(choices)}, got {value!r}')
        return value

    def vector(self, key: str, length: int | None = None, default: Any = ..., *,
               positive: bool = False, nonnegative: bool = False) -> np.ndarray:
        value = self.raw(key, default)
        if isinstance(value, (int, float)) and not isinstance(value, bool) and length is not None:
            value = [value] * length  # a scalar broadcasts to every entry
        if not isinstance(value, (list, tuple)):
            raise self.error(key, f'must be a list of numbers, got {value!r}')
        if length is not None and len(value) != length:
            raise self.error(key, f'must have {length} entries, has {len(value)}')
        for item in value:
            if isinstance(item, bool) or not isinstance(item, (int, float)):
                raise self.error(key, f'entries must be numbers, got {item!r}')
        array = np.asarray(value, dtype=float)
        if not np.all(np.isfinite(array)):
            raise self.error(key, 'entries must be finite')
        if positive and np.any(array <= 0.0):
            raise self.error(key, 'entries must be positive')
        if nonnegative and np.any(array < 0.0):
            raise self.error(key, 'entries must be non-negative')
        return array
