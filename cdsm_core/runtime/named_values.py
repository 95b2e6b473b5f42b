"""Named values for the ~/state topics: typed states and the one flattening of them.

A controller's ``state()`` is a :class:`NamedValues` dataclass (its fields in order; see
cdsm_core/control/interface.py); a node adds its own entries in a plain mapping.  Either
flattens alike: {'sigma_q': array([a, b, c]), 'zeta_hat': z, 'status': 0} becomes names
['sigma_q.1', 'sigma_q.2', 'sigma_q.3', 'zeta_hat', 'status'] (1-based, as the joints are
named) and the matching float values.  The headless bags (cdsm_core/sim/experiment.py) and
the nodes' StatePublisher (cdsm_ros/messages.py) use these functions, so the analyzer reads
both alike.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Mapping

import numpy as np

_FIELD_NAMES: dict[type, tuple[str, ...]] = {}


class NamedValues:
    """Base of the typed states: a dataclass whose fields are the named values, in order.

    Each field is a float, an int (a status code) or a 1-D array; it keeps its name on the
    topic (a vector field ``pi_hat`` becomes ``pi_hat.1`` ... ``pi_hat.r``)."""

    __slots__ = ()

    def keys(self) -> tuple[str, ...]:
        cls = type(self)
        names = _FIELD_NAMES.get(cls)
        if names is None:
            names = _FIELD_NAMES[cls] = tuple(f.name for f in dataclasses.fields(cls))
        return names

    def items(self) -> Iterator[tuple[str, object]]:
        return ((key, getattr(self, key)) for key in self.keys())

    def as_dict(self) -> dict[str, object]:
        """The fields as a mapping, in order (a node adds its own entries to it)."""
        return dict(self.items())

    def __getitem__(self, key: str):
        if key not in self.keys():
            raise KeyError(key)
        return getattr(self, key)


State = NamedValues | Mapping


def flatten_state(state: State) -> tuple[list[str], np.ndarray]:
    """(names, values) of a typed state or a mapping; values as one float array."""
    names: list[str] = []
    for key, value in state.items():
        array = np.asarray(value, dtype=float)
        if array.ndim == 0:
            names.append(key)
        elif array.ndim == 1:
            names.extend(f'{key}.{i + 1}' for i in range(array.size))
        else:
            raise ValueError(f'named value {key!r} must be a scalar or a vector, got shape {array.shape}')
    return names, state_values(state)


def state_values(state: State) -> np.ndarray:
    """The values of :func:`flatten_state`, in its order, without building the names
    (the per-cycle path: the names of a layout are built once)."""
    # one list, one array: an array per value and a concatenate cost several times more
    values: list = []
    for _, value in state.items():
        if isinstance(value, np.ndarray):
            values.extend(value.ravel().tolist())
        elif isinstance(value, (list, tuple)):
            values.extend(np.ravel(np.asarray(value, dtype=float)).tolist())
        else:
            values.append(value)
    return np.array(values, dtype=float)
