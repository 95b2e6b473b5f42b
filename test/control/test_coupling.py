"""Coupled joint gains (cdsm_core/control/coupling.py): a law's ``coupling`` C makes each gain
the full matrix diag(k)^1/2 C diag(k)^1/2.

Checked against what it claims, not the formula copied: each law's mu for a given error is
the full matrix (built here by hand from a mass matrix the model gives) times the error;
C = I is exactly the diagonal law; the tuner's per-joint scaling of k scales the matrix; a
bad C is refused naming the field; (24) in matrix form against eigenvalues."""
import copy

import numpy as np
import pytest
import yaml

from cdsm_core.config import ConfigError
from cdsm_core.control import registry
from cdsm_core.control.adaptive import condition_24
from cdsm_core.control.interface import JointReference, JointSample
from cdsm_core.model.generated import generated_robot

N = 3
ROBOT = generated_robot(N)
M0 = ROBOT.mass_matrix(np.zeros(N))
#: a mass-shaped gain s M0: k = s diag(M0), C = M0's correlation (what `cdsm gains` writes)
CORRELATION = M0 / np.sqrt(np.outer(np.diag(M0), np.diag(M0)))


def sections(coupling):
    with open('config/generated3/controllers.yaml') as f:
        data = yaml.safe_load(f)
    if coupling is not None:
        for name in ('theorem1', 'theorem2', 'pid', 'pd_gravity'):
            data[name]['coupling'] = np.asarray(coupling).tolist()
    return data


def make(law, data, tmp_path):
    path = tmp_path / 'controllers.yaml'
    path.write_text(yaml.safe_dump(data))
    return registry.make(law, ROBOT, path, registry.HIGH)


def mu_for(controller, q_tilde, dq_tilde):
    q_d = np.full(N, 0.1)
    q = q_d - q_tilde
    sample = JointSample(q=q, dq=-dq_tilde)
    reference = JointReference(q_d=q_d, dq_d=np.zeros(N), ddq_d=np.zeros(N))
    controller.reset(0.0, sample)
    return controller.update(0.004, 0.004, sample, reference), controller.state()


def full(k):
    return np.sqrt(np.outer(k, k)) * CORRELATION


@pytest.mark.parametrize('law', ['pd_gravity', 'pid', 'theorem1'])
def test_mu_is_the_full_matrix_times_the_error(law, tmp_path):
    q_tilde, dq_tilde = np.array([0.01, -0.02, 0.015]), np.array([0.05, 0.0, -0.03])
    data = sections(CORRELATION)
    coupled = make(law, data, tmp_path)
    plain = make(law, sections(None), tmp_path)
    _, s_coupled = mu_for(coupled, q_tilde, dq_tilde)
    _, s_plain = mu_for(plain, q_tilde, dq_tilde)
    mu_c = np.asarray(s_coupled.mu)
    mu_p = np.asarray(s_plain.mu)
    section = data[law]
    if law == 'theorem1':
        # (15): the same law but K_D sigma_q with the full K_D; the rest (Phi pi_hat + omega) equal
        sigma = np.asarray(s_coupled.sigma_q)
        k_d = np.asarray(section['K_D'])
        expected = mu_p - k_d * sigma + full(k_d) @ sigma
        # the robust term and the regressor do not depend on K_D: the difference is the damping alone
        assert np.allclose(mu_c, expected, rtol=1e-9, atol=1e-12)
    else:
        k_p, k_d = np.asarray(section['K_P']), np.asarray(section['K_D'])
        extra = 0.0
        if law == 'pid':
            k_i = np.asarray(section['K_I'])
            integral = 0.004 * q_tilde                        # one step of the integrator
            extra = full(k_i) @ integral - k_i * integral
        expected = mu_p - k_p * q_tilde - k_d * dq_tilde + full(k_p) @ q_tilde + full(k_d) @ dq_tilde + extra
        assert np.allclose(mu_c, expected, rtol=1e-9, atol=1e-12)
    assert not np.allclose(mu_c, mu_p)                        # the coupling changed something


def test_identity_coupling_is_the_diagonal_law(tmp_path):
    q_tilde, dq_tilde = np.array([0.01, -0.02, 0.015]), np.array([0.05, 0.0, -0.03])
    for law in ('theorem1', 'theorem2', 'pid', 'pd_gravity'):
        a = mu_for(make(law, sections(np.eye(N)), tmp_path), q_tilde, dq_tilde)[1]
        b = mu_for(make(law, sections(None), tmp_path), q_tilde, dq_tilde)[1]
        assert np.allclose(a.mu, b.mu, rtol=1e-12, atol=1e-12), law


def test_mass_shaped_gain_places_every_mode_together():
    """The point of it: with k = s diag(M0) and C = M0's correlation, M0^-1 K has every
    eigenvalue at s (a diagonal gain of the same diagonal spreads them)."""
    s = 7.0
    k = s * np.diag(M0)
    modes = np.linalg.eigvals(np.linalg.solve(M0, full(k))).real
    assert np.allclose(modes, s, rtol=1e-9)
    spread = np.linalg.eigvals(np.linalg.solve(M0, np.diag(k))).real
    assert spread.max() / spread.min() > 10.0


def test_a_retuned_diagonal_scales_the_matrix(tmp_path):
    law = make('pd_gravity', sections(CORRELATION), tmp_path)
    before = law.K_D_matrix.copy()
    law.retune({'K_D': list(4.0 * law.K_D)})
    assert np.allclose(law.K_D_matrix, 4.0 * before, rtol=1e-12)


@pytest.mark.parametrize('coupling, message', [
    (np.eye(2), 'must have 3 entries'),
    (np.eye(3)[:2], 'n x n'),
    (np.array([[1.0, 0.5, 0.0], [0.4, 1.0, 0.0], [0.0, 0.0, 1.0]]), 'symmetric'),
    (2.0 * np.eye(3), 'unit diagonal'),
    (np.array([[1.0, 0.9, 0.9], [0.9, 1.0, -0.9], [0.9, -0.9, 1.0]]), 'positive definite'),
])
def test_a_bad_coupling_is_refused_naming_the_field(coupling, message, tmp_path):
    data = sections(None)
    data['pd_gravity']['coupling'] = coupling.tolist()
    with pytest.raises(ConfigError, match=message) as err:
        make('pd_gravity', data, tmp_path)
    assert 'pd_gravity.coupling' in str(err.value)


def test_coupling_needs_one_lambda_for_the_slotine_li_laws(tmp_path):
    data = sections(CORRELATION)
    data['theorem1']['Lambda'] = [5.0, 4.0, 5.0]
    with pytest.raises(ConfigError, match='same Lambda') as err:
        make('theorem1', data, tmp_path)
    assert 'theorem1.Lambda' in str(err.value)


def test_condition_24_in_matrix_form():
    F = np.full(N, 0.2)
    K = full(np.array([1.0, 0.5, 0.2]))
    assert condition_24(np.full(N, 1.0), K, F) == []                  # 1/2 < alpha <= 1: any SPD K_D
    assert condition_24(np.full(N, 0.5), K, F)                        # alpha = 1/2: outside
    # alpha > 1: F - (alpha - 1) K_D must stay positive definite
    alpha_ok = 1.0 + 0.9 / np.linalg.eigvalsh(np.linalg.solve(np.diag(np.sqrt(F)), np.linalg.solve(
        np.diag(np.sqrt(F)), K).T))[-1]
    assert condition_24(np.full(N, alpha_ok), K, F) == []
    assert np.linalg.eigvalsh(np.diag(F) - (alpha_ok - 1.0) * K)[0] > 0
    assert condition_24(np.full(N, 1.0 + 1.1 * (alpha_ok - 1.0) / 0.9), K, F)


def test_the_coupled_pid_integral_term_stays_within_its_limit(tmp_path):
    data = sections(CORRELATION)
    data['pid']['integral_limit'] = [0.05, 0.05, 0.05]
    pid = make('pid', copy.deepcopy(data), tmp_path)
    q_d = np.full(N, 0.1)
    sample = JointSample(q=q_d - 0.2, dq=np.zeros(N))
    reference = JointReference(q_d=q_d, dq_d=np.zeros(N), ddq_d=np.zeros(N))
    pid.reset(0.0, sample)
    for k in range(200):
        pid.update(0.004 * (k + 1), 0.004, sample, reference)
        term = np.asarray(pid.state().integral_term)
        assert np.all(np.abs(term) <= 0.05 + 1e-12)
    assert np.max(np.abs(term)) == pytest.approx(0.05, rel=1e-9)   # it reached the limit, along its direction
