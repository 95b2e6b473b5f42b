"""A node's parameters: declared with a description and a range from its schema
(cdsm_core/node_parameters.py), refused with a :class:`ParameterError` naming the node and
the parameter; the config files they name resolved (:func:`config_path`)."""
from __future__ import annotations

import math
import os
from pathlib import Path

from cdsm_core.config import PACKAGE, config_candidates, config_file


def config_path(name: str) -> str:
    """``config/<name>``: of the checkout this code runs from, if it runs from one; else of
    the package the ament index finds; else of this environment's prefix (a pip install into
    a venv puts it there, and the PyPI wheels do not set AMENT_PREFIX_PATH).  The one
    resolver of cdsm_core.config plus the ament index, which only the ROS layer has."""
    candidates = config_candidates(name)
    try:                 # the package the ament index finds, after a checkout, before the prefix
        from ament_index_python.packages import get_package_share_directory
        share = Path(get_package_share_directory(PACKAGE)) / 'config' / name
        candidates.insert(len(candidates) - 1, share)
    except Exception:  # PackageNotFoundError, or no ament index at all
        pass
    return str(config_file(name, candidates))


class ParameterError(ValueError):
    """A node parameter is missing, of the wrong type or out of range; names the parameter."""


def declare(node, name: str, default, description: str, lo=None, hi=None, choices=None,
            read_only: bool = True):
    """Declare one parameter with a description (and a range or choices); return its value.

    Type errors, out-of-range values (from a --params-file too) raise ParameterError naming
    the node and the parameter, before the node builds anything that moves."""
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
    from rclpy.exceptions import (InvalidParameterTypeException, InvalidParameterValueException,
                                  ParameterException)
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if choices:
        descriptor.additional_constraints = 'one of: ' + ', '.join(choices)
    if lo is not None:
        if isinstance(default, float):
            descriptor.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
        else:
            descriptor.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
    where = f'{node.get_fully_qualified_name()}: parameter {name!r}'
    try:
        value = node.declare_parameter(name, default, descriptor).value
    except InvalidParameterTypeException as exc:
        raise ParameterError(f'{where}: wrong type ({exc}); expected {type(default).__name__}') from None
    except InvalidParameterValueException:
        raise ParameterError(f'{where}: value out of range [{lo}, {hi}]') from None
    except ParameterException as exc:
        raise ParameterError(f'{where}: {exc}') from None
    if choices and value not in choices:
        raise ParameterError(f'{where}: {value!r} is not one of {", ".join(choices)}')
    if isinstance(value, float) and not math.isfinite(value):
        raise ParameterError(f'{where}: must be finite, got {value}')
    return value


def _config_file(node, name: str, path: str, filename: str) -> str:
    """A config-file parameter's value: '' means share/cdsm_ros/config/<filename> of the
    installed package, else the source tree's config/<filename>; the file must exist."""
    path = path or config_path(filename)
    if not os.path.isfile(path):
        raise ParameterError(f'{node.get_fully_qualified_name()}: parameter {name!r}: no such file {path}')
    return path


def declare_parameters(node, schema):
    """Declare every parameter of ``schema`` (one of cdsm_core/node_parameters.py's, the source
    of config/nodes.yaml) with its description and range; return the values as the schema's
    typed object, config-file paths resolved ('' = the package's config/<file>)."""
    from cdsm_core.config import default_of, settings
    from cdsm_core.node_parameters import explain
    values = {}
    for f, spec in settings(schema):
        value = declare(node, f.name, default_of(f), explain(spec), spec.lo, spec.hi, spec.choices,
                        read_only=spec.changes == 'start')
        values[f.name] = _config_file(node, f.name, value, spec.config_file) if spec.config_file else value
    return schema(**values)
