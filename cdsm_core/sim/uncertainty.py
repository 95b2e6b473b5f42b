"""The uncertainty set of the Monte-Carlo campaign (config/uncertainty.yaml) and its realisations.

A *realisation* is one as-built robot in one run: every uncertain quantity drawn from the
ranges of ``config/uncertainty.yaml`` by one seed (numpy's SeedSequence(seed)), applied to
copies of the nominal robot.yaml and plant.yaml data.  The controllers never see it: they
are built from the nominal robot.yaml (README, "The experiment and the controllers").

What a realisation changes (uniform draws, independent unless said):

* links: mass, each centre-of-mass coordinate and each inertia by a factor; a payload on
  the plug (a point mass at the tool point, folded into link n by the parallel-axis rule);
* kinematics: every joint origin after the first and the plug's tool point move by an
  in-plane offset (link lengths as built), so the plug pose of the true robot differs from
  the nominal forward kinematics of the same joint angles: the plug error is real;
* cables: attachment offsets (plant.yaml's mechanism, drawn from the realisation's seed),
  capstan coefficient with the sliding-direction model (cdsm_core/sim/plant.py), stiffness
  per cable;
* joints: viscous friction factor per joint, Coulomb torque per joint;
* drives: rotor inertia (J_m, J_s, M_T together) and guide damping C_T by a factor per drive;
* sensors: joint-encoder and load-cell noise; the loop (cdsm_core/sim/loop_model.py): delay,
  jitter, loss; the initial offset of the experiment (every joint, same sign as the paper).

Training and held-out realisations are two disjoint seed ranges (``seeds``); the schema
refuses overlapping ones.  A range is ``[low, high]``; an empty, reversed or non-physical
one is a ConfigError naming the field.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cdsm_core.config import CONTROL_PERIOD, Fields, load_yaml, parse, setting


def _range(description, unit='', *, lo=None, hi=None, below=None, positive=False):
    return setting(description, unit, kind='vector', length=2, lo=lo, hi=hi, below=below, positive=positive)


def _check_range(fields: Fields, key: str, value, spec) -> None:
    low, high = float(value[0]), float(value[1])
    if not (np.isfinite(low) and np.isfinite(high)):
        raise fields.error(key, f'must be finite, got [{low}, {high}]')
    if low > high:
        raise fields.error(key, f'reversed range: low {low} > high {high}')
    if spec.positive and low <= 0.0:
        raise fields.error(key, f'non-physical: must be > 0, got low {low}')
    if spec.lo is not None and low < spec.lo:
        raise fields.error(key, f'non-physical: must be >= {spec.lo}, got low {low}')
    if spec.hi is not None and high > spec.hi:
        raise fields.error(key, f'non-physical: must be <= {spec.hi}, got high {high}')
    if spec.below is not None and high >= spec.below:
        raise fields.error(key, f'non-physical: must be < {spec.below}, got high {high}')


class _Ranges:
    """Mixin: every [low, high] field checked (reversed, non-physical)."""

    def check(self, fields: Fields) -> None:
        from cdsm_core.config import settings
        for f, spec in settings(self):
            if spec.kind == 'vector' and spec.length == 2:
                _check_range(fields, f.name, getattr(self, f.name), spec)


@dataclass(frozen=True, kw_only=True)
class LinkRanges(_Ranges):
    mass_factor: np.ndarray = _range('factor on each link mass', positive=True)
    com_factor: np.ndarray = _range('factor on each centre-of-mass coordinate', positive=True)
    inertia_factor: np.ndarray = _range('factor on each link inertia (I_xx, I_yy, I_zz alike)', positive=True)
    payload_mass: np.ndarray = _range('point mass at the plug tool point', 'kg', lo=0.0)


@dataclass(frozen=True, kw_only=True)
class KinematicRanges:
    joint_offset: float = setting('half width of the in-plane offset of joints 2..n and the tool point', 'm',
                                  nonnegative=True, hi=0.05)
    attachment_offset: float = setting('half width of the in-plane offset of every cable attachment point',
                                       'm', nonnegative=True, hi=0.05)


@dataclass(frozen=True, kw_only=True)
class CableRanges(_Ranges):
    capstan_friction: np.ndarray = _range('capstan coefficient mu (sliding-direction model)', lo=0.0, hi=1.0)
    stiction_speed: float = setting('v_s of the sliding model', 'm/s', positive=True)
    stiffness: np.ndarray = _range('stiffness k_i of each cable', 'N/m', positive=True)


@dataclass(frozen=True, kw_only=True)
class JointRanges(_Ranges):
    viscous_factor: np.ndarray = _range("factor on each joint's nominal viscous friction", lo=0.0)
    coulomb_torque: np.ndarray = _range('Coulomb torque tau_c of each joint', 'N m', lo=0.0)


@dataclass(frozen=True, kw_only=True)
class DriveRanges(_Ranges):
    rotor_inertia_factor: np.ndarray = _range('factor on J_m, J_s and M_T of each drive', positive=True)
    slider_damping_factor: np.ndarray = _range('factor on the guide damping C_T of each drive', lo=0.0)


@dataclass(frozen=True, kw_only=True)
class SensorRanges(_Ranges):
    joint_noise_counts: np.ndarray = _range('joint encoder noise sigma', 'counts', lo=0.0)
    load_cell_noise: np.ndarray = _range('load cell noise sigma', 'N', lo=0.0)


@dataclass(frozen=True, kw_only=True)
class CalibrationRanges(_Ranges):
    load_cell_bias: np.ndarray = _range('zero error of each load cell', 'N')
    load_cell_scale: np.ndarray = _range('gain error of each load cell (1 = calibrated)', positive=True)
    torque_constant: np.ndarray = _range('torque each drive delivers per unit commanded', positive=True)
    screw_lead_factor: np.ndarray = _range('true ball-screw lead over the nominal one', positive=True)
    encoder_zero_offset: np.ndarray = _range('joint encoder reading at the true zero (homing error)', 'rad')


@dataclass(frozen=True, kw_only=True)
class LoopRanges(_Ranges):
    delay: np.ndarray = _range('sample -> command at the drives (at most one control period)', 's', lo=0.0,
                               hi=CONTROL_PERIOD)
    jitter: np.ndarray = _range('half-normal jitter sigma (at most one control period)', 's', lo=0.0,
                                hi=CONTROL_PERIOD)
    loss: np.ndarray = _range('probability that a command is lost', lo=0.0, below=1.0)


@dataclass(frozen=True, kw_only=True)
class SeedRange:
    start: int = setting('first seed', kind='integer', lo=0)
    count: int = setting('number of seeds', kind='integer', lo=1)

    @property
    def seeds(self) -> range:
        return range(self.start, self.start + self.count)


@dataclass(frozen=True, kw_only=True)
class SeedSettings:
    training: SeedRange = setting('realisations tuning may see', kind='section', schema=SeedRange)
    held_out: SeedRange = setting('realisations every reported figure comes from', kind='section',
                                  schema=SeedRange)

    def check(self, fields: Fields) -> None:
        a, b = self.training.seeds, self.held_out.seeds
        if a.start < b.stop and b.start < a.stop:
            raise fields.error('held_out', f'seeds {b.start}..{b.stop - 1} overlap the training seeds '
                                           f'{a.start}..{a.stop - 1}')


@dataclass(frozen=True, kw_only=True)
class UncertaintySettings(_Ranges):
    """config/uncertainty.yaml's ``uncertainty`` section."""

    links: LinkRanges = setting('link inertial parameters and the payload', kind='section', schema=LinkRanges)
    kinematics: KinematicRanges = setting('as-built geometry', kind='section', schema=KinematicRanges)
    cables: CableRanges = setting('capstan friction and cable stiffness', kind='section', schema=CableRanges)
    joints: JointRanges = setting('joint friction', kind='section', schema=JointRanges)
    drives: DriveRanges = setting('ball-screw drives', kind='section', schema=DriveRanges)
    sensors: SensorRanges = setting('sensor noise', kind='section', schema=SensorRanges)
    calibration: CalibrationRanges | None = setting(
        'calibration errors of the sensors and drives, each drawn per device from a stream of its own '
        '(a set without them draws everything else as before); absent = exact calibration', kind='section',
        schema=CalibrationRanges, default=None)
    loop: LoopRanges = setting('the modelled loop', kind='section', schema=LoopRanges)
    initial_offset: np.ndarray = _range('initial offset from the path on every joint', 'rad', lo=0.0, hi=0.5)
    seeds: SeedSettings = setting('training and held-out seed ranges', kind='section', schema=SeedSettings)


def load_uncertainty(path: str | Path, data: dict | None = None) -> UncertaintySettings:
    """Parse config/uncertainty.yaml (any problem: ConfigError naming file and field)."""
    data = load_yaml(path) if data is None else data
    root = Fields(data, path)
    return parse(UncertaintySettings, root.section('uncertainty'))


@dataclass(frozen=True)
class Realisation:
    """One draw: the true robot's and plant's config data, the loop and the initial offset."""

    seed: int
    robot_data: dict
    plant_data: dict
    initial_offset: np.ndarray
    drawn: dict                       # the scalar draws, for the results table


def _u(rng, pair, size=None):
    return rng.uniform(float(pair[0]), float(pair[1]), size)


def draw(settings: UncertaintySettings, seed: int, robot_data: dict, plant_data: dict,
         plane_axes: tuple[int, int] = (0, 2)) -> Realisation:
    """The realisation of ``seed``: copies of robot.yaml's and plant.yaml's data with every
    uncertain quantity drawn.  Same seed, same realisation (SeedSequence(seed))."""
    if int(seed) < 0:
        raise ValueError(f'seed must be >= 0, got {seed}')
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 9]))
    robot = copy.deepcopy(robot_data)
    plant = copy.deepcopy(plant_data)
    s = settings
    links = robot['robot']['links']
    n = len(links)
    drawn: dict = {}
    # links: mass, com, inertia factors
    for k, link in enumerate(links):
        link['mass'] = float(link['mass']) * float(_u(rng, s.links.mass_factor))
        link['com'] = [float(c) * float(_u(rng, s.links.com_factor)) for c in link['com']]
        f = float(_u(rng, s.links.inertia_factor))
        link['inertia'] = {key: float(v) * f for key, v in link['inertia'].items()}
    # kinematics: joint origins 2..n and the tool point, in plane
    half = s.kinematics.joint_offset
    for link in links[1:]:
        xyz = [float(v) for v in link['joint']['origin']['xyz']]
        for axis in plane_axes:
            xyz[axis] += float(rng.uniform(-half, half))
        link['joint']['origin']['xyz'] = xyz
    ee = robot['robot']['end_effector']
    tool = [float(v) for v in ee['xyz']]
    for axis in plane_axes:
        tool[axis] += float(rng.uniform(-half, half))
    ee['xyz'] = tool
    # payload: a point mass at the tool point of the plug's link (parallel-axis rule)
    payload = float(_u(rng, s.links.payload_mass))
    drawn['payload_mass'] = payload
    if payload > 0.0:
        name = ee['link']
        link = next(item for item in links if item['name'] == name)
        m0, c0 = float(link['mass']), np.array(link['com'], float)
        p = np.array(tool, float)
        m1 = m0 + payload
        c1 = (m0 * c0 + payload * p) / m1
        inertia = dict(link['inertia'])
        for key, (a, b) in (('ixx', (1, 2)), ('iyy', (0, 2)), ('izz', (0, 1))):
            d0, dp = c0 - c1, p - c1
            inertia[key] = (float(inertia[key]) + m0 * (d0[a] ** 2 + d0[b] ** 2)
                            + payload * (dp[a] ** 2 + dp[b] ** 2))
        link.update(mass=m1, com=[float(v) for v in c1], inertia=inertia)
    # drives: rotor inertia and guide damping factors (one per drive)
    drive = robot['drive']
    m = len(robot['cables']['routing'])
    f_rot = _u(rng, s.drives.rotor_inertia_factor, m)
    for key in ('motor_inertia', 'screw_inertia', 'slider_mass'):
        drive[key] = [float(v) for v in np.broadcast_to(np.asarray(drive[key], float), (m,)) * f_rot]
    damping = np.broadcast_to(np.asarray(drive['slider_damping'], float), (m,)) * _u(rng, s.drives.slider_damping_factor, m)
    # plant truth
    p = plant['plant']
    truth = p['truth']
    mu = float(_u(rng, s.cables.capstan_friction))
    drawn['capstan_friction'] = mu
    nominal_viscous = np.broadcast_to(np.asarray(robot['robot']['viscous_friction']['coefficients'], float), (n,))
    viscous = nominal_viscous * _u(rng, s.joints.viscous_factor, n)
    coulomb = _u(rng, s.joints.coulomb_torque, n)
    stiffness = _u(rng, s.cables.stiffness, m)
    drawn['mean_stiffness'] = float(stiffness.mean())
    truth.update(capstan_friction=mu, capstan_direction='sliding', stiction_speed=s.cables.stiction_speed,
                 viscous_friction=[float(v) for v in viscous], cable_stiffness=[float(v) for v in stiffness],
                 slider_damping=[float(v) for v in damping])
    truth['coulomb_friction'] = dict(truth.get('coulomb_friction', {}), torque=[float(v) for v in coulomb])
    truth['attachment_offsets'] = {'range': float(s.kinematics.attachment_offset),
                                   'seed': int(rng.integers(0, 2 ** 31))}
    sensors = p['sensors']
    sensors['joint_encoder']['noise_counts'] = float(_u(rng, s.sensors.joint_noise_counts))
    sensors['load_cell']['noise'] = float(_u(rng, s.sensors.load_cell_noise))
    loop = dict(p.get('loop', {}))
    loop.update(delay=float(_u(rng, s.loop.delay)), jitter=float(_u(rng, s.loop.jitter)),
                jitter_distribution='half_normal', loss=float(_u(rng, s.loop.loss)), stalls=[], seed=None)
    p['loop'] = loop
    p['seed'] = int(rng.integers(0, 2 ** 31))          # sensor noise and latency streams
    if s.calibration is not None:
        # a stream of its own: adding these left every other draw of a seed as it was
        cal, c = np.random.default_rng(np.random.SeedSequence([int(seed), 10])), s.calibration
        bias, scale = _u(cal, c.load_cell_bias, m), _u(cal, c.load_cell_scale, m)
        sensors['load_cell'].update(bias=[float(v) for v in bias], scale=[float(v) for v in scale])
        torque = _u(cal, c.torque_constant, m)
        lead = np.broadcast_to(np.asarray(drive['lead'], float), (m,)) * _u(cal, c.screw_lead_factor, m)
        truth.update(torque_constant=[float(v) for v in torque], screw_lead=[float(v) for v in lead])
        zero = _u(cal, c.encoder_zero_offset, n)
        sensors['joint_encoder']['zero_offset'] = [float(v) for v in zero]
        drawn.update(mean_load_cell_bias=float(bias.mean()), mean_load_cell_scale=float(scale.mean()),
                     mean_torque_constant=float(torque.mean()), mean_encoder_offset=float(np.abs(zero).mean()))
    offset = np.full(n, float(_u(rng, s.initial_offset)))
    drawn.update(delay=loop['delay'], jitter=loop['jitter'], loss=loop['loss'],
                 initial_offset=float(offset[0]), mean_coulomb=float(coulomb.mean()),
                 mean_viscous=float(viscous.mean()))
    return Realisation(int(seed), robot, plant, offset, drawn)
