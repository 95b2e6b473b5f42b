"""Controller internals as flat (name, value) lists for the ~/state topics.

A state dict {'sigma_q': array([a, b, c]), 'zeta_hat': z, 'status': 0} becomes
names ['sigma_q.1', 'sigma_q.2', 'sigma_q.3', 'zeta_hat', 'status'] (1-based, as the
joints are named) and the matching float values.  The headless bags and the nodes
use this one function, so the analyzer reads both alike.
"""
from __future__ import annotations

import numpy as np


def flatten_state(state: dict) -> tuple[list[str], list[float]]:
    names: list[str] = []
    values: list[float] = []
    for key, value in state.items():
        array = np.asarray(value, dtype=float)
        if array.ndim == 0:
            names.append(key)
            values.append(float(array))
        else:
            flat = array.ravel()
            names.extend(f'{key}.{i + 1}' for i in range(flat.size))
            values.extend(float(v) for v in flat)
    return names, values


def unflatten(names, values) -> dict[str, np.ndarray | float]:
    """Inverse of flatten_state (vectors come back as arrays)."""
    out: dict[str, list] = {}
    for name, value in zip(names, values):
        key, _, index = name.rpartition('.')
        if key and index.isdigit():
            out.setdefault(key, []).append(float(value))
        else:
            out[name] = float(value)
    return {k: (np.array(v) if isinstance(v, list) else v) for k, v in out.items()}
