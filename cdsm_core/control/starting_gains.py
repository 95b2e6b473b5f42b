"""Starting gains from a robot's own model: a controllers file for a robot nobody has tuned.

``cdsm gains --robot R --experiment E --out controllers.yaml`` writes every law's section
(theorem1, theorem2, pid, pd_gravity, the Theorem 1 ablations, low_level), the tension
distribution and the trajectory check, each value with the rule and the numbers it came
from.  The rules are the ones config/controllers.yaml states for the prototype, written
once as functions of the model, so a new robot gets the same reasoning instead of the
prototype's numbers:

* **the tension loop sets every bandwidth.**  The slider-cable mode of the drives,
  omega_c = sqrt(k / m_r) (cable stiffness k, the slider's reflected mass m_r =
  (J_motor + J_screw) / D^2 + M_T, the heaviest drive; the prototype: 35 rad/s), is what
  the joint loops lean on;
* **joint gains follow the arm's coupled inertia, mode by mode.**  A diagonal gain K acts on
  the arm through M(q)^-1 K: its modes are the eigenvalues of M^-1 K, and in a serial chain
  they are far faster than K_ii / M_ii (for the generated 6-link arm, the inertia a joint
  feels with the others free, 1 / (M^-1)_ii, is 100-400x below M_ii).  So every joint gain
  is s W, W = diag(1 / (M^-1)_ii) (median along the experiment's path), with the scale s
  that puts the fastest mode along the path, lambda_W = max_q lambda_max(M^-1 W), where
  the hand-tuned gains put it: Theorems 1 and 2's K_D at 2 omega_c (the prototype's: 36
  rad/s, the planar arm's: 75 rad/s, config/planar2/controllers.yaml; at 1 omega_c the
  planar arm's Theorem 1 tripped the drives), PID's K_D at 4 omega_c (the prototype's
  tuned 145 rad/s, bench/tune_pid.py) and
  K_P at (0.48 omega_c)^2 (its tuned sqrt = 16.7 rad/s), K_I = 8 K_P (its tuned 8 1/s),
  PD + gravity as PID; the error dynamics Lambda = 5 1/s (the paper's);
* **PID holds the arm with nothing but its gains** (it has no model), so two checks on the
  rigid arm linearised along the path, M e'' + K_D e' + (K_P + dG/dq) e + K_I int e = 0:
  K_P is scaled up until gravity takes back at most 0.8 of it in any direction,
  lambda_max(-K_P^-1/2 dG/dq K_P^-1/2) <= 0.8 (the prototype's tuned PID runs at 0.81; the
  CASPR arm stands inverted and took back 1.5: K_P + dG/dq indefinite, the arm fell and PID
  tripped the drives at 2.5 s), then K_I / K_P is lowered from 8 in 2^-1/4 steps until every
  pole of that linearisation has a negative real part (the prototype and the planar arm keep
  8; the generated 3-link arm's was at +0.04 1/s with 8 and gets 6.7, the 6-link's 5.7, the
  CASPR arm's 0.71);
* **adaptation as fast as the damping allows** (19): K_pi,i = max_j rms(Phi_ji)^2 /
  (0.5 K_D,j), the regressor Phi(q_d, q_d', q_d', q_d'') along the path (each parameter's
  adaptation acts like an integral gain at most 0.5 K_D on any joint), then 10x faster as
  the prototype's full-plant tuning found, floored at 0.01 (0.1 for a column the path never
  excites);
* **robust terms scaled to the arm's lightest mode**: the isotropic gain rho / epsilon1 moves
  the lightest mode of the arm, so rho / epsilon1 = 1.5 omega_c min_q lambda_min(M(q)) (the
  prototype's hand value 1.7 N m s/rad; with 1 omega_c the planar arm's Theorem 1 tripped),
  with the prototype's layer epsilon1 = 0.3 rad/s (a thinner layer chatters behind the
  command latency); Theorem 2's zeta_max^2 / epsilon2 the same gain;
* **the low level in the drive's own units**: active damping 2 x 0.7 sqrt(k m_r) (damping
  ratio 0.7 of the slider-cable mode), Theorem 3's Lambda1 = omega_c / 14 and K_s + 1 =
  0.886 omega_c (the prototype's 2.5 and 30 at 35 rad/s), K_r = 2 (the paper's);
* **tensions as fractions of the cables' range** [tau_min, tau_max]: planning floor
  tau_min + 2.5 %, reference tau_min + 16.7 %, trajectory margin 12.5 % (the prototype's 40,
  150 and 100 N of [20, 800]).

The laws come from the registry (cdsm_core/control/registry.py): a registered law without a
rule here gets a comment in the file saying its section must be written by hand (a new law
is one file, one registry line, its section -- and, if it should start from the model, its
rule here).

What this does not do: tune, or shape gains across joints.  It gives a start that runs a
new robot without a trip (test/control/test_starting_gains.py runs the generated 3-link arm,
config/generated3/, which nobody tuned, through the headless loop with it), which `cdsm
campaign --stage tune` then improves on.

**Where diagonal gains stop**: one scale per joint cannot place the modes of M^-1 W when they
spread far: the prototype's spread 12x, the planar arm's 8x, the generated 3-link arm's 109x,
but the generated 6-link arm (config/generated6/) ~2900x.  With the prototype's drives its
Theorems 1 and 2 ran without a trip at RMS 0.24 and 0.39 rad on its 0.15 rad wave and PID
tripped the drives at 3.8 s; with drives sized for it (below) 0.14, 0.38 and PID 0.27 rad, no
trip.  The laws accept a full symmetric positive-definite gain (``coupling``,
cdsm_core/control/coupling.py), but the obvious matrix rule does not rescue that arm: gains
shaped by the path's mean mass matrix, K = s M_bar (every mode of M^-1 K within 1.2x of s),
tripped all three laws within 1.1 s at s = 2 omega_c (the initial error asks 120 N m of
joint 1, whose torque box is 3.3), tripped Theorem 1 and PID at s = omega_c, and at
s = omega_c / 2 ran the Theorems without a trip but drifted to RMS 0.3-0.4 rad (PID tripped
at 4.6 s; all measured with the prototype's drives).  So these rules stay diagonal and the
file warns beyond ``MODE_SPREAD_WARNING``.

**What the rules take as given: drives that suit the arm.**  Every bandwidth here leans on the
slider-cable mode, which is only the loop's mode if the drives are not far heavier than the
arm they pull: lambda_max(M^-1 J diag(m_r) J^T) along the path, (omega_a / omega_c)^2 with
omega_a the arm on its cables, is 7.3 on the prototype, 19.3 on the planar arm, 6.1 on the
generated 3-link arm.  With the prototype's drives the CASPR 2R arm (config/caspr2r/) had
2300 (every law tripped the drives within 2.4-3.7 s) and the 6-link arm 52 (PID tripped
while the tensions lagged their set-points by ~20 N); both robot.yaml files now size their
drives and cable stiffness by stated rules (config/caspr2r/robot.yaml, drive:) and run every
law without a trip.  `cdsm gains` does not choose drives: that is the robot config's job.
"""
from __future__ import annotations

import math

import numpy as np

#: where the prototype's hand- and search-tuned gains put the fastest mode of M^-1 K, in
#: units of omega_c (module docstring; test/control/test_starting_gains.py recomputes them)
THEOREM_DAMPING_MODE = 2.0
ROBUST_MODE = 1.5
PID_DAMPING_MODE = 4.0
PID_STIFFNESS_MODE = 0.48
LAMBDA = 5.0
PID_INTEGRAL_RATE = 8.0
#: the most of PID's K_P that gravity may take back along the path, lambda_max(-K_P^-1/2 dG/dq
#: K_P^-1/2): the prototype's tuned PID runs at 0.81 (PID has no model: K_P alone holds an arm
#: whose gravity pushes it away, as the inverted CASPR arm's; module docstring)
PID_GRAVITY_SHARE = 0.8
#: the integral rate K_I / K_P is lowered from PID_INTEGRAL_RATE in steps of this factor (a
#: quarter of a halving: the files carry two digits) until the rigid arm's linearisation is
#: stable, at most PID_INTEGRAL_STEPS times (8 / 2^10: below that the integral is off)
PID_INTEGRAL_STEP = 2.0 ** -0.25
PID_INTEGRAL_STEPS = 40
ADAPTATION_SHARE = 0.5
ADAPTATION_SPEED_UP = 10.0
EPSILON1 = 0.3
EPSILON2 = 2.0
SLIDER_DAMPING_RATIO = 0.7
LOW_LAMBDA1_PER_OMEGA = 1.0 / 14.0
LOW_KS_PER_OMEGA = 0.886
#: a spread of the modes of M^-1 W beyond this: the file warns that diagonal gains cannot
#: place them (the module docstring's 6-link arm)
MODE_SPREAD_WARNING = 300.0


def _round(x: float, digits: int = 2) -> float:
    """x to ``digits`` significant digits (the files carry gains, not computations)."""
    if x == 0 or not math.isfinite(x):
        return float(x)
    return float(round(x, digits - 1 - int(math.floor(math.log10(abs(x))))))


def _vector(values) -> list[float]:
    return [_round(float(v)) for v in values]


def gravity_stiffness(robot, q, h: float = 1e-6) -> np.ndarray:
    """dG/dq at q by central differences, symmetrised (G of (1) is a potential's gradient)."""
    columns = [(robot.gravity(q + h * e) - robot.gravity(q - h * e)) / (2 * h) for e in np.eye(len(q))]
    S = np.array(columns).T
    return 0.5 * (S + S.T)


def gravity_share(k_p, facts: 'PathFacts') -> float:
    """max along the path of lambda_max(-K_P^-1/2 dG/dq K_P^-1/2): how much of the stiffness K_P
    gravity takes back in the worst direction (1: K_P + dG/dq singular, the arm falls)."""
    r = 1.0 / np.sqrt(np.asarray(k_p, float))
    return max(float(np.linalg.eigvalsh(-(r[:, None] * S * r[None, :]))[-1]) for S in facts.gravity_stiffness)


def pid_slowest_pole(k_p, k_i, k_d, facts: 'PathFacts') -> float:
    """The largest real part of the poles of PID on the rigid arm, linearised at each path sample:
    M e'' + K_D e' + (K_P + dG/dq) e + K_I int e = 0 (e = q~; no cables, no delay), state
    (int e, e, e').  Negative: the integral does not destabilise the arm it holds."""
    n = len(k_p)
    zero, one = np.zeros((n, n)), np.eye(n)
    worst = -math.inf
    for M, S in zip(facts.masses, facts.gravity_stiffness):
        Minv = np.linalg.inv(M)
        A = np.block([[zero, one, zero], [zero, zero, one],
                      [-Minv @ np.diag(k_i), -Minv @ (np.diag(k_p) + S), -Minv @ np.diag(k_d)]])
        worst = max(worst, float(np.linalg.eigvals(A).real.max()))
    return worst


def pid_rules(k_p, k_d, facts: 'PathFacts') -> tuple[np.ndarray, float, float]:
    """(K_P, K_I / K_P, gravity share before scaling): K_P scaled up until gravity takes back at
    most PID_GRAVITY_SHARE of it, then the integral rate lowered from PID_INTEGRAL_RATE until the
    rigid linearisation (pid_slowest_pole, with the gains as the file rounds them) is stable."""
    share = gravity_share(k_p, facts)
    k_p = k_p * max(1.0, share / PID_GRAVITY_SHARE)
    rate = PID_INTEGRAL_RATE
    for _ in range(PID_INTEGRAL_STEPS):
        rounded = (np.array(_vector(v)) for v in (k_p, rate * k_p, k_d))
        if pid_slowest_pole(*rounded, facts) < 0.0:
            return k_p, rate, share
        rate *= PID_INTEGRAL_STEP
    return k_p, 0.0, share


class PathFacts:
    """What the rules read off the model along the experiment's path."""

    def __init__(self, robot, table: dict, every: int = 5):
        q, dq, ddq = (np.asarray(table[k], float)[::every] for k in ('q', 'dq', 'ddq'))
        masses = [robot.mass_matrix(x) for x in q]
        inverses = [np.linalg.inv(M) for M in masses]
        # the inertia each joint feels with the others free, and the modes of M^-1 W along the
        # path (the eigenvalues of W^1/2 M^-1 W^1/2, similar to M^-1 W), once per sample
        self.effective_inertia = np.median([1.0 / np.diag(Minv) for Minv in inverses], axis=0)
        root = np.sqrt(self.effective_inertia)
        modes = [np.linalg.eigvalsh(root[:, None] * Minv * root[None, :]) for Minv in inverses]
        self.fastest_mode = max(float(m[-1]) for m in modes)                 # lambda_W
        self.mode_spread = max(float(m[-1] / m[0]) for m in modes)           # how far one diagonal scale is from placing them all
        self.lightest_mode_inertia = min(float(np.linalg.eigvalsh(M)[0]) for M in masses)
        self.gravity = np.max([np.abs(robot.gravity(x)) for x in q], axis=0)
        # M(q) and the gravity stiffness dG/dq (the Hessian of the potential, symmetric) along the
        # path: what PID's rules (pid_rules) linearise the arm with
        self.masses = masses
        self.gravity_stiffness = [gravity_stiffness(robot, x) for x in q]
        phi = np.array([robot.regressor(a, b, b, c) for a, b, c in zip(q, dq, ddq)])   # (N, n, p)
        self.regressor_rms = np.sqrt(np.mean(phi ** 2, axis=0))                      # (n, p)
        drive, cables = robot.drive, robot.cables
        self.reflected_mass = float(np.max(drive.reflected_mass))
        self.stiffness = float(cables.stiffness)
        self.omega_c = math.sqrt(self.stiffness / self.reflected_mass)
        self.tension = (float(cables.tension_min), float(cables.tension_max))
        self.parameter_names = robot.parameter_names()


def derive(robot, table: dict) -> tuple[dict, dict, PathFacts]:
    """(controllers data, reasons, facts): the controllers.yaml sections for ``robot`` along
    the path ``table`` (t, q, dq, ddq of the experiment, cdsm_core.control.trajectory), one
    reason string per (section, key), and the model's facts the rules read."""
    f = PathFacts(robot, table)
    W, wc = f.effective_inertia, f.omega_c
    per_mode = W / f.fastest_mode          # a gain s x this has its fastest mode at s rad/s
    why: dict[tuple[str, str], str] = {}
    out: dict[str, dict] = {}

    lo, hi = f.tension
    span = hi - lo
    out['tension_distribution'] = {'reference': _round(lo + span / 6.0, 3), 'tension_min': _round(lo + 0.025 * span, 3),
                                   'rate_filter_time_constant': 0.01}
    why['tension_distribution', 'reference'] = f'tau_min + 1/6 of [{lo:g}, {hi:g}] N (the prototype: 150 of [20, 800])'
    why['tension_distribution', 'tension_min'] = 'tau_min + 2.5 % of the range: the tension loop\'s transient error'
    why['tension_distribution', 'rate_filter_time_constant'] = '10 ms filter on the differenced set-point (as the prototype)'
    out['trajectory_acceptance'] = {'tension_margin': _round(0.125 * span, 2), 'max_start_ahead': 10.0}
    why['trajectory_acceptance', 'tension_margin'] = '12.5 % of the tension range left to the feedback (the prototype: 100 of 780 N)'
    why['trajectory_acceptance', 'max_start_ahead'] = "the trajectory publisher's largest start_delay"

    lam = LAMBDA
    k_d = THEOREM_DAMPING_MODE * wc * per_mode
    why_kd = (f'fastest mode of M^-1 K_D along the path at 2 omega_c = {2 * wc:.3g} rad/s: K_D = 2 omega_c W / '
              'lambda_W, '
              f'W = 1/(M^-1)_ii = {np.array2string(W, precision=3, separator=", ")} kg m^2, '
              f'lambda_W = {f.fastest_mode:.3g}')
    excited = f.regressor_rms.max(axis=0) > 1e-9
    k_pi = np.where(excited, np.max(f.regressor_rms ** 2 / (ADAPTATION_SHARE * k_d[:, None]), axis=0)
                    / ADAPTATION_SPEED_UP, 0.1)
    k_pi = np.where(excited, np.maximum(k_pi, 0.01), k_pi)
    why_kpi = ('max_j rms(Phi_ji)^2 / (0.5 K_D,j) along the path, 10x faster, floored at 0.01 (0.1: never excited); '
               'order ' + ', '.join(f.parameter_names))
    robust_gain = ROBUST_MODE * wc * f.lightest_mode_inertia
    rho = EPSILON1 * robust_gain
    projection = {'enabled': True, 'relative_width': 0.5, 'absolute_width': 0.05, 'boundary_layer': 0.1}
    theorem1 = {'tuning': ['Lambda', 'K_D', 'K_pi', 'rho', 'epsilon1'], 'Lambda': _vector(np.full(robot.n, lam)),
                'K_D': _vector(k_d), 'K_pi': _vector(k_pi), 'rho': _round(rho), 'epsilon1': EPSILON1,
                'pi_hat0_factor': 0.9, 'max_dt': 0.008, 'projection': dict(projection)}
    out['theorem1'] = theorem1
    why['theorem1', 'Lambda'] = "the paper's 5 1/s"
    why['theorem1', 'K_D'] = why_kd
    why['theorem1', 'K_pi'] = why_kpi
    why['theorem1', 'rho'] = (f'rho / epsilon1 = 1.5 omega_c min lambda_min(M) = 1.5 x {wc:.3g} x '
                              f"{f.lightest_mode_inertia:.3g}: the isotropic robust gain on the arm's lightest mode")
    why['theorem1', 'epsilon1'] = "the prototype's layer: a thinner one chatters behind the command latency"
    zeta_max = math.sqrt(EPSILON2 * robust_gain)
    out['theorem2'] = {'tuning': ['Lambda', 'K_D', 'K_pi', 'zeta_max', 'epsilon2', 'beta0'],
                       'Lambda': _vector(np.ones(robot.n)), 'K_D': _vector(k_d), 'K_pi': _vector(k_pi),
                       'lambda': 0.5, 'beta0': 0.01, 'beta': 0.01, 'epsilon2': EPSILON2,
                       'zeta_hat0': _round(zeta_max / 2), 'zeta_min': 0.0, 'zeta_max': _round(zeta_max),
                       'pi_hat0_factor': 0.9, 'max_dt': 0.008, 'projection': dict(projection)}
    why['theorem2', 'Lambda'] = 'the largest alpha with (24) independent of F'
    why['theorem2', 'K_D'] = 'as theorem1'
    why['theorem2', 'K_pi'] = 'as theorem1'
    why['theorem2', 'zeta_max'] = 'zeta_max^2 / epsilon2 = theorem1\'s rho / epsilon1'
    why['theorem2', 'zeta_hat0'] = 'half the cap'
    pid_kd = PID_DAMPING_MODE * wc * per_mode
    k_p, rate, share = pid_rules((PID_STIFFNESS_MODE * wc) ** 2 * per_mode, pid_kd, f)
    out['pid'] = {'tuning': ['K_P', 'K_I', 'K_D'], 'K_P': _vector(k_p), 'K_I': _vector(rate * k_p),
                  'K_D': _vector(pid_kd), 'integral_limit': _vector(np.maximum(1.5 * f.gravity, 0.5)),
                  'max_dt': 0.008}
    why['pid', 'K_P'] = (f'fastest mode of M^-1 K_P at (0.48 omega_c)^2 = ({PID_STIFFNESS_MODE * wc:.3g} rad/s)^2, '
                         "the prototype's tuned PID (bench/tune_pid.py)")
    if share > PID_GRAVITY_SHARE:
        why['pid', 'K_P'] += (f'; x {share / PID_GRAVITY_SHARE:.3g}: gravity took back {share:.3g} of it, '
                              f'at most {PID_GRAVITY_SHARE:g} (lambda_max(-K_P^-1/2 dG/dq K_P^-1/2))')
    why['pid', 'K_I'] = "8 K_P: the prototype's tuned 8 1/s (bench/tune_pid.py)"
    if rate != PID_INTEGRAL_RATE:
        why['pid', 'K_I'] = (f'{rate:.3g} K_P: the prototype\'s 8 1/s lowered by 2^-1/4 steps until PID on the rigid '
                             'arm linearised along the path (M, dG/dq) is stable' + ('' if rate else ': never, integral off'))
    why['pid', 'K_D'] = f"fastest mode of M^-1 K_D at 4 omega_c = {PID_DAMPING_MODE * wc:.3g} rad/s, the prototype's tuned PID"
    why['pid', 'integral_limit'] = '1.5 x the largest gravity torque along the path (at least 0.5 N m)'
    out['pd_gravity'] = {'tuning': ['K_P', 'K_D'], 'K_P': list(out['pid']['K_P']), 'K_D': list(out['pid']['K_D'])}
    why['pd_gravity', 'K_P'] = why['pd_gravity', 'K_D'] = '= pid (the same joint bandwidth and damping)'
    out['theorem1_fixed'] = {'tuning': ['Lambda', 'K_D', 'rho', 'epsilon1'], 'adaptation': False,
                             **{k: theorem1[k] for k in ('Lambda', 'K_D', 'K_pi', 'rho', 'epsilon1',
                                                         'pi_hat0_factor', 'max_dt')}}
    why['theorem1_fixed', 'adaptation'] = 'the ablation: theorem1 with adaptation off'
    out['theorem1_no_robust'] = {'tuning': ['Lambda', 'K_D', 'K_pi'],
                                 **{k: theorem1[k] for k in ('Lambda', 'K_D', 'K_pi', 'epsilon1', 'pi_hat0_factor',
                                                             'max_dt', 'projection')}, 'rho': 0.0}
    why['theorem1_no_robust', 'rho'] = 'the ablation: theorem1 without its robust term'
    damping = 2 * SLIDER_DAMPING_RATIO * math.sqrt(f.stiffness * f.reflected_mass)
    out['low_level'] = {'form': 'scaled', 'Lambda1': _round(wc * LOW_LAMBDA1_PER_OMEGA),
                        'K_s': _round(LOW_KS_PER_OMEGA * wc - 1.0), 'K_r': 2.0, 'active_damping': _round(damping),
                        'damping_stiffness': f.stiffness, 'max_dt': 0.008, 'friction_feedforward': False}
    why['low_level', 'Lambda1'] = (f'omega_c / 14: the slider-cable mode omega_c = sqrt(k / m_r) = sqrt({f.stiffness:g} / '
                                   f'{f.reflected_mass:.3g}) = {wc:.3g} rad/s (the prototype: 2.5 at 35)')
    why['low_level', 'K_s'] = '0.886 omega_c - 1 (the prototype: 30 at 35 rad/s)'
    why['low_level', 'K_r'] = "the paper's value"
    why['low_level', 'active_damping'] = 'damping ratio 0.7 of the slider-cable mode: 2 x 0.7 sqrt(k m_r)'
    why['low_level', 'damping_stiffness'] = 'the nominal cable stiffness (robot config)'
    from cdsm_core.control import registry
    sections = {law.section for law in registry.LAWS.values()}
    unknown = set(out) - sections - {'tension_distribution', 'trajectory_acceptance'}
    if unknown:                          # a rule for a law the registry no longer has
        raise RuntimeError(f'starting rules for unregistered sections: {sorted(unknown)}')
    return out, why, f


def controllers_yaml(robot, table: dict, source: str = '') -> str:
    """The controllers file: every section of :func:`derive`, each value with its reason."""
    data, why, facts = derive(robot, table)
    lines = [f'# Starting gains for {robot.name} ({source or "its robot config"}), derived from its model by',
             '# `cdsm gains` (cdsm_core/control/starting_gains.py): the rules of config/controllers.yaml',
             '# as functions of the model.  Not tuned: `cdsm campaign --stage tune` improves on them.',
             f'# The modes of M^-1 W along the path spread {facts.mode_spread:.0f}x.']
    if facts.mode_spread > MODE_SPREAD_WARNING:
        lines.append(f'# WARNING: beyond {MODE_SPREAD_WARNING:.0f}x one gain per joint cannot place them all: expect '
                     'slow, poorly damped modes (cdsm_core/control/starting_gains.py, "Where diagonal gains stop").')
    lines.append('')

    def scalar(v) -> str:
        if isinstance(v, bool):
            return 'true' if v else 'false'
        if isinstance(v, str):
            return v
        return repr(float(v)) if isinstance(v, float) else str(v)

    def value(v) -> str:
        if isinstance(v, list):
            return '[' + ', '.join(scalar(x) for x in v) + ']'
        return scalar(v)

    for section, entries in data.items():
        lines.append(f'{section}:')
        for key, v in entries.items():
            if isinstance(v, dict):
                lines.append(f'  {key}:')
                lines.extend(f'    {k}: {value(x)}' for k, x in v.items())
                continue
            reason = why.get((section, key))
            lines.append(f'  {key}: {value(v)}' + (f'    # {reason}' if reason else ''))
        lines.append('')
    from cdsm_core.control import registry
    for section in (law.section for law in registry.LAWS.values() if law.section not in data):
        lines.append(f'# {section}: no starting rule (cdsm_core/control/starting_gains.py): write its section by hand')
    return '\n'.join(lines)
