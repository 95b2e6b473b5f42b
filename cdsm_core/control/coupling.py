"""Coupled joint gains: a full symmetric positive-definite gain matrix from a per-joint vector.

A law's section may carry ``coupling``, a unit-diagonal symmetric positive-definite n x n
matrix C.  Each of the law's joint gains then acts as the full matrix

    K = diag(k)^1/2 C diag(k)^1/2,        k the gain's per-joint vector (its diagonal),

so ``K_D`` (and ``K_P``, ``K_I``) stay per-joint vectors -- the diagonal of the matrix, what
`cdsm campaign`'s tuning scales -- and C says how the joints share them.  Without
``coupling`` (C = I) every gain is the diagonal matrix it always was.

Why: a diagonal gain K acts on the arm through M(q)^-1 K, and in a long serial chain one
diagonal scale cannot place the modes of M^-1 K when they spread far (the generated 6-link
arm's ~2900x): the distal modes run far faster than the proximal ones.  A gain shaped by
the mass matrix, K = s M_bar (C = M_bar's correlation matrix), puts every mode of M^-1 K
near s (cdsm_core/control/starting_gains.py writes it).

Where the paper's proofs stand with a full K_D: (15) is written with a diagonal K_D, but
Theorem 1's V of (27) and the step from (30) to (32), sigma_q^T K_D sigma_q = dq~^T K_D dq~ +
2 q~^T Lambda K_D dq~ + q~^T Lambda K_D Lambda q~, need only K_D symmetric positive definite
and commuting with Lambda; Theorem 2's Q of (45) is then positive definite when
F + (I - Lambda) K_D and Lambda K_D Lambda + Lambda K_D (Lambda - I) are.  So with
``coupling`` the Slotine-Li laws require one Lambda for every joint (Lambda = alpha I commutes
with any K_D), and (24) is checked in that matrix form (adaptive.condition_24).  PD + gravity's
V = 1/2 q'^T M q' + 1/2 q~^T K_P q~ holds for any symmetric positive-definite K_P, K_D.
"""
from __future__ import annotations

import numpy as np

from cdsm_core.config import Fields, setting

#: how far from symmetric and from a unit diagonal a written C may be (it is read from YAML)
TOLERANCE = 1e-9


def coupling_setting():
    """The ``coupling`` field of a law's schema (module docstring)."""
    return setting('unit-diagonal symmetric positive-definite C coupling the joint gains: each gain acts as '
                   'diag(k)^1/2 C diag(k)^1/2 (k its per-joint vector); null = diagonal gains',
                   kind='vectors', length='n', default=None)


def check_coupling(coupling, fields: Fields, key: str = 'coupling') -> None:
    """A ConfigError naming ``key`` unless C is n x n, symmetric, unit-diagonal and positive definite."""
    if coupling is None:
        return
    C = np.asarray(coupling, float)
    if C.ndim != 2 or C.shape[0] != C.shape[1]:
        raise fields.error(key, f'must be an n x n matrix (one row per joint), got {C.shape[0]} rows of {C.shape[1]}')
    if np.max(np.abs(C - C.T)) > TOLERANCE:
        raise fields.error(key, 'must be symmetric')
    if np.max(np.abs(np.diag(C) - 1.0)) > TOLERANCE:
        raise fields.error(key, 'must have a unit diagonal (the per-joint gains are the diagonal)')
    if np.linalg.eigvalsh(C)[0] <= 0.0:
        raise fields.error(key, f'must be positive definite (least eigenvalue {np.linalg.eigvalsh(C)[0]:.3g})')


def coupled(gain, coupling) -> np.ndarray | None:
    """K = diag(k)^1/2 C diag(k)^1/2 for the per-joint vector k; None without coupling."""
    if coupling is None:
        return None
    root = np.sqrt(np.asarray(gain, float))
    return root[:, None] * np.asarray(coupling, float) * root[None, :]


def check_uniform_lambda(Lambda, coupling, fields: Fields) -> None:
    """With ``coupling``, one Lambda for all joints: Lambda = alpha I commutes with any K_D
    (module docstring)."""
    if coupling is not None and np.ptp(np.asarray(Lambda, float)) > 0.0:
        raise fields.error('Lambda', 'with coupling, every joint needs the same Lambda (Lambda K_D must be '
                                     f'symmetric for (27)-(32)), got {np.asarray(Lambda).tolist()}')
