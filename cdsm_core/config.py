"""Reading and validating YAML configuration.

Every problem in a config file raises one :class:`ConfigError` that names the
file and the dotted path of the field (``robot.links[1].mass``), before any
object is built and long before anything moves.
"""
from __future__ import annotations

import copy
import dataclasses
import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml


class ConfigError(ValueError):
    """A configuration file is missing a field or holds an invalid value."""

    def __init__(self, field: str, message: str, path: str | Path | None = None):
        self.field = field
        self.message = message
        self.path = str(path) if path is not None else '<dict>'
        super().__init__(f'{self.path}: {field}: {message}')


#: The control period [s]: the paper's 4 ms POWERLINK cycle (section 6.1).  The one place it is
#: written: every node's ``period`` parameter defaults to it (cdsm_core/node_parameters.py), the
#: headless loop runs at it, and the analysis falls back to it for a bag without samples.
CONTROL_PERIOD = 0.004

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

    def _name(self, key: str | int) -> str:
        if isinstance(key, int):                     # an item of a list
            return f'{self.prefix}[{key}]'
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


# ---------------------------------------------------------------------- schemas
# A schema is a frozen dataclass whose fields are made with :func:`setting`: each field
# carries its description, unit, bounds and default, so one definition validates a config
# section (:func:`parse`), declares a node's ROS parameters (cdsm_ros/parameters.py) and writes
# the documentation (cdsm_core/node_parameters.py renders config/nodes.yaml and README's
# parameter table from it; a test keeps them equal).

CHANGES = ('start', 'live', 'inactive')
KINDS = ('number', 'integer', 'string', 'bool', 'vector', 'vectors', 'strings', 'section', 'sections')


@dataclass(frozen=True)
class Setting:
    """What a schema field accepts and why (the metadata of a :func:`setting` field)."""

    description: str
    unit: str = ''
    kind: str = 'number'
    length: str | int | None = None       # vector(s): 'n' joints, 'm' cables, 'p' parameters, or a count
    positive: bool = False
    nonnegative: bool = False
    lo: float | None = None               # inclusive range (a ROS parameter's range too)
    hi: float | None = None
    below: float | None = None            # exclusive upper bound (a probability < 1)
    choices: tuple[str, ...] | None = None
    key: str | None = None                # the YAML name where it is not a Python name ('lambda')
    schema: type | None = None            # kind 'section' / 'sections': the nested schema (of each item)
    config_file: str | None = None        # a config-file path parameter: '' = config/<config_file>
    reason: str = ''                      # why the default is what it is (config/nodes.yaml comments)
    # When the value may change (a ROS parameter set at run time): 'start' read once at
    # start-up (read-only); 'live' takes effect from the next sample (gains); 'inactive' only
    # while the managed node is not active (safety settings of the drives).
    changes: str = 'start'

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f'kind must be one of {", ".join(KINDS)}, got {self.kind!r}')
        if self.changes not in CHANGES:
            raise ValueError(f'changes must be one of {", ".join(CHANGES)}, got {self.changes!r}')


def setting(description: str, unit: str = '', *, default: Any = dataclasses.MISSING, **spec):
    """A schema field (see :class:`Setting`); no ``default`` = a required field."""
    meta = {'setting': Setting(description, unit, **spec)}
    if isinstance(default, (list, dict)):
        return dataclasses.field(default_factory=lambda: copy.deepcopy(default), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def gain(description: str, unit: str = '', **spec):
    """A controller gain: a :func:`setting` that may change while the law runs (``live``)."""
    return setting(description, unit, changes='live', **spec)


def safety_setting(description: str, unit: str = '', **spec):
    """A safety setting of the drives: may change only while the node is not active."""
    return setting(description, unit, changes='inactive', **spec)


def settings(schema) -> list[tuple[dataclasses.Field, Setting]]:
    """The fields of a schema (class or instance) with their settings, in declaration order."""
    return [(f, f.metadata['setting']) for f in dataclasses.fields(schema) if 'setting' in f.metadata]


def default_of(field_: dataclasses.Field) -> Any:
    """A field's default (a fresh copy for lists), or dataclasses.MISSING if required."""
    if field_.default_factory is not dataclasses.MISSING:
        return field_.default_factory()
    return field_.default


def key_of(field_: dataclasses.Field, spec: Setting) -> str:
    return spec.key or field_.name


def parse(schema: type, fields: Fields, sizes: dict[str, int] | None = None,
          ignored: tuple[str, ...] = ('paper',)):
    """Validate one config section against ``schema`` and return the typed object.

    Unknown keys are refused naming the file and the field (a misspelt gain must not fall
    back to its default); ``ignored`` keys (the paper's printed values, kept for reference)
    are skipped.  ``sizes`` gives the vector lengths ('n', 'm', 'p').  After the fields, the
    schema's ``check(fields)`` method (if any) applies rules across fields."""
    sizes = sizes or {}
    specs = settings(schema)
    allowed = [key_of(f, s) for f, s in specs]
    for key in fields.data:
        if key not in allowed and key not in ignored:
            raise fields.error(str(key), f'unknown field (expected one of: {", ".join(sorted(allowed))})')
    values = {f.name: _read(fields, key_of(f, s), s, default_of(f), sizes) for f, s in specs}
    try:
        obj = schema(**values)
    except ValueError as exc:                        # the schema's own __post_init__ rules
        raise ConfigError(fields.prefix or '<root>', str(exc), fields.path) from None
    check = getattr(obj, 'check', None)
    if check is not None:
        check(fields)
    return obj


def _read(fields: Fields, key: str, spec: Setting, default: Any, sizes: dict[str, int]) -> Any:
    if default is dataclasses.MISSING:
        default = ...                                # Fields' "required"
    if default is None and fields.raw(key, None) is None:
        return None                                  # optional, and not given (or null)
    if spec.kind == 'section':                       # a required one must be there; else {} = its defaults
        return parse(spec.schema, fields.section(key, ... if default is ... else {}), sizes)
    if spec.kind == 'sections':
        if not fields.has(key) and default is not ...:
            return default
        return tuple(parse(spec.schema, item, sizes) for item in fields.sections(key))
    if spec.kind in ('vector', 'vectors'):
        length = sizes[spec.length] if isinstance(spec.length, str) else spec.length
        try:
            if spec.kind == 'vector':
                return fields.vector(key, length, default, positive=spec.positive, nonnegative=spec.nonnegative)
            rows = fields.raw(key, default)          # a list of vectors, each of `length`
            if not isinstance(rows, list):
                raise fields.error(key, f'must be a list of vectors, got {rows!r}')
            items = Fields(dict(enumerate(rows)), fields.path, fields._name(key))
            return np.array([items.vector(k, length, positive=spec.positive, nonnegative=spec.nonnegative)
                             for k in range(len(rows))]).reshape(len(rows), length or 0)
        except ConfigError as exc:
            if not isinstance(spec.length, str) or 'entries, has' not in exc.message:
                raise
            what = {'n': 'joints', 'm': 'cables', 'p': 'inertial parameters'}.get(spec.length, spec.length)
            raise ConfigError(exc.field, f'{exc.message} (the robot has {spec.length} = {length} {what})',
                              exc.path) from None
    if spec.kind == 'integer':
        value = fields.integer(key, default, minimum=None if spec.lo is None else int(spec.lo))
    elif spec.kind == 'string':
        return fields.string(key, default, choices=spec.choices)
    elif spec.kind == 'bool':
        value = fields.raw(key, default)
        if not isinstance(value, bool):
            raise fields.error(key, f'must be true or false, got {value!r}')
        return value
    elif spec.kind == 'strings':
        value = fields.raw(key, default)
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise fields.error(key, f'must be a list of strings, got {value!r}')
        return list(value)
    else:
        value = fields.number(key, default, positive=spec.positive, nonnegative=spec.nonnegative)
    if spec.lo is not None and value < spec.lo or spec.hi is not None and value > spec.hi:
        raise fields.error(key, f'must lie in [{spec.lo}, {spec.hi}], got {value}')
    if spec.below is not None and value >= spec.below:
        raise fields.error(key, f'must be < {spec.below}, got {value}')
    return value


def describe(schema: type, prefix: str = '', collapse: tuple[type, ...] = ()) -> list[dict]:
    """One row per field (nested sections flattened to dotted names) for the documentation:
    name, kind, unit, default, description, reason.  A section whose schema is in
    ``collapse`` (documented elsewhere) is one row."""
    rows = []
    for f, s in settings(schema):
        name = f'{prefix}{key_of(f, s)}'
        if s.kind in ('section', 'sections') and s.schema not in collapse:
            rows += describe(s.schema, name + ('[].' if s.kind == 'sections' else '.'))
            continue
        default = default_of(f)
        kind = s.kind if s.kind != 'vector' else f'vector ({s.length})' if s.length else 'vector'
        rows.append(dict(name=name, kind=kind, unit=s.unit,
                         default='required' if default is dataclasses.MISSING else default,
                         description=s.description, reason=s.reason, spec=s))
    return rows
