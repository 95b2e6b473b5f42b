"""plant.yaml's schema (cdsm_core/config.py: parse) and the flat view the plant reads
(PlantConfig), and the true robot's config from the nominal one (perturbed_robot_config).
The values and their reasons live in config/plant.yaml; the plant in cdsm_core/sim/plant.py.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cdsm_core.config import Fields, parse, setting
from cdsm_core.sim.loop_model import LoopModel

# One schema per section (cdsm_core/config.py: parse); PlantConfig below is the flat view
# the plant reads.  The values and their reasons live in config/plant.yaml.
@dataclass(frozen=True, kw_only=True)
class IntegrationSettings:
    substep: float = setting('RK4 step inside a cycle (at most max_interval)', 's', positive=True)
    max_interval: float = setting('longest interval with frozen configuration terms', 's', positive=True)
    max_angle: float = setting('largest joint rotation within one frozen interval', 'rad', positive=True)

    def check(self, fields: Fields) -> None:
        if self.substep > self.max_interval:
            raise fields.error('substep', f'must not exceed max_interval ({self.max_interval}), '
                                          f'got {self.substep}')


@dataclass(frozen=True, kw_only=True)
class AttachmentOffsetSettings:
    range: float = setting('half-width of the uniform offset of each attachment point, per in-plane '
                           'coordinate', 'm', nonnegative=True)
    seed: int | None = setting("seed of the offsets (a fixed as-built robot); null = the run's seed",
                               kind='integer', lo=0, default=None)


@dataclass(frozen=True, kw_only=True)
class CoulombFrictionSettings:
    torque: np.ndarray = setting('tau_c of tau_c tanh(q\'/v_c); 0 = off', 'N m', kind='vector', length='n',
                                 nonnegative=True)
    velocity_scale: float = setting('v_c of the tanh', 'rad/s', positive=True)


@dataclass(frozen=True, kw_only=True)
class TruthSettings:
    attachment_offsets: AttachmentOffsetSettings = setting(
        'mounting tolerance of eyelets, guides and pulleys', kind='section', schema=AttachmentOffsetSettings)
    capstan_friction: float = setting('true capstan coefficient mu of (A4)', nonnegative=True)
    capstan_direction: str = setting("fixed: tension always falls away from the drive, exp(-mu phi) as (A4); "
                                     "sliding: the friction opposes the cable's sliding through each bend "
                                     "(reverses while paying out)", kind='string',
                                     choices=('fixed', 'sliding'), default='fixed')
    stiction_speed: float = setting('sliding model: v_s of the smooth sign tanh(v/v_s) of the sliding speed',
                                    'm/s', positive=True, default=5.0e-3)
    viscous_friction: np.ndarray = setting('true joint viscous friction F_ii', 'N m s/rad', kind='vector',
                                           length='n', nonnegative=True)
    coulomb_friction: CoulombFrictionSettings = setting('smooth Coulomb joint friction', kind='section',
                                                        schema=CoulombFrictionSettings)
    cable_stiffness: np.ndarray | None = setting("true k_i; null = the robot config's cables.stiffness",
                                                 'N/m', kind='vector', length='m', positive=True, default=None)
    cable_damping: np.ndarray = setting('cable damping c_i, only while taut', 'N s/m', kind='vector',
                                        length='m', nonnegative=True)
    slider_damping: np.ndarray | None = setting("true guide damping C_T; null = the robot config's",
                                                'N s/m', kind='vector', length='m', nonnegative=True,
                                                default=None)
    torque_constant: np.ndarray | None = setting('torque each drive applies per unit it is commanded (its motor '
                                                 "torque constant against the drive's nominal one; a warm "
                                                 'motor gives less); null = 1', kind='vector', length='m',
                                                 positive=True, default=None)
    screw_lead: np.ndarray | None = setting("true ball-screw lead D of (8)-(9); null = the robot config's "
                                            '(what the controllers use)', 'm/rad', kind='vector', length='m',
                                            positive=True, default=None)


@dataclass(frozen=True, kw_only=True)
class ResetSettings:
    pretension: float = setting('preferred tension of the initial static balance', 'N', positive=True)
    min_pretension: float = setting('lowest tension the initial balance allows', 'N', positive=True)

    def check(self, fields: Fields) -> None:
        if self.pretension < self.min_pretension:
            raise fields.error('pretension', f'must be >= min_pretension ({self.min_pretension})')


@dataclass(frozen=True, kw_only=True)
class EncoderSettings:
    counts_per_rev: float = setting('encoder counts per revolution', positive=True)
    noise_counts: float = setting('encoder noise (sigma)', 'counts', nonnegative=True)


@dataclass(frozen=True, kw_only=True)
class MotorEncoderSettings(EncoderSettings):
    velocity_window: float = setting("the drive's velocity differencing window", 's', positive=True)


@dataclass(frozen=True, kw_only=True)
class JointEncoderSettings(EncoderSettings):
    zero_offset: np.ndarray | None = setting('reading at the true zero of each joint (homing error): the '
                                             'encoder reads q + offset; null = 0', 'rad', kind='vector',
                                             length='n', default=None)


@dataclass(frozen=True, kw_only=True)
class LoadCellSettings:
    resolution: float = setting('load cell resolution', 'N', nonnegative=True)
    noise: float = setting('load cell noise (sigma)', 'N', nonnegative=True)
    bias: np.ndarray | None = setting('zero error of each load cell: it reads scale * tau0 + bias; null = 0',
                                      'N', kind='vector', length='m', default=None)
    scale: np.ndarray | None = setting('gain error of each load cell (1 = calibrated); null = 1',
                                       kind='vector', length='m', positive=True, default=None)


@dataclass(frozen=True, kw_only=True)
class SensorSettings:
    joint_encoder: JointEncoderSettings = setting('joint encoders', kind='section', schema=JointEncoderSettings)
    motor_encoder: MotorEncoderSettings = setting('motor encoders', kind='section', schema=MotorEncoderSettings)
    load_cell: LoadCellSettings = setting('load cells', kind='section', schema=LoadCellSettings)


@dataclass(frozen=True, kw_only=True)
class PlantSettings:
    """plant.yaml's ``plant`` section."""

    seed: int = setting('default run seed (sensor noise) when a caller passes none', kind='integer',
                        lo=0, default=0)
    loop: LoopModel = setting('the loop between the controllers and the drives (delay, jitter, loss, '
                              'stalls); absent = the ideal loop', kind='section', schema=LoopModel,
                              default=LoopModel())
    integration: IntegrationSettings = setting('the integrator', kind='section', schema=IntegrationSettings)
    truth: TruthSettings = setting('the true arm, cables and drives', kind='section', schema=TruthSettings)
    reset: ResetSettings = setting('the initial static balance', kind='section', schema=ResetSettings)
    sensors: SensorSettings = setting('encoders and load cells', kind='section', schema=SensorSettings)


@dataclass(frozen=True)
class PlantConfig:
    substep: float                # RK4 step inside a cycle [s]
    max_interval: float           # longest interval with frozen configuration terms [s]
    max_angle: float              # largest joint rotation within one frozen interval [rad]
    attachment_offset: float      # half-width of the uniform offset per in-plane coordinate [m]
    attachment_seed: int | None   # None: draw the offsets from the run seed
    capstan_friction: float       # true mu of (A4)
    capstan_sliding: bool         # friction follows the sliding direction (else exp(-mu phi) always)
    stiction_speed: float         # v_s of the sliding model's tanh [m/s]
    viscous_friction: np.ndarray  # true F_ii [N m s/rad]
    coulomb_torque: np.ndarray    # tau_c [N m]; 0 switches Coulomb friction off
    coulomb_velocity: float       # v_c of the tanh [rad/s]
    cable_stiffness: np.ndarray | None  # k_i [N/m]; None: the robot config's value
    cable_damping: np.ndarray     # c_i [N s/m], only while taut
    slider_damping: np.ndarray | None   # C_T [N s/m]; None: the robot config's value
    pretension: float             # reset: preferred tension [N]
    min_pretension: float         # reset: lowest tension allowed [N]
    joint_counts: float           # joint encoder counts per revolution
    joint_noise: float            # joint encoder noise [counts, sigma]
    motor_counts: float           # motor encoder counts per revolution
    motor_noise: float            # motor encoder noise [counts, sigma]
    motor_velocity_window: float  # drive's velocity differencing window [s]
    load_cell_resolution: float   # [N]
    load_cell_noise: float        # [N, sigma]
    seed: int                     # default seed
    torque_constant: np.ndarray | None = None    # applied / commanded torque per drive; None: 1
    screw_lead: np.ndarray | None = None         # true D [m/rad]; None: the robot config's
    joint_zero_offset: np.ndarray | None = None  # encoder reading at the true zero [rad]; None: 0
    load_cell_bias: np.ndarray | None = None     # [N]; None: 0
    load_cell_scale: np.ndarray | None = None    # None: 1

    @classmethod
    def from_dict(cls, data: dict, n: int, m: int, path: str | Path | None = None) -> 'PlantConfig':
        """plant.yaml's mapping (its ``plant`` section, or the section itself), validated by
        :class:`PlantSettings` (unknown keys refused naming the field)."""
        root = Fields(data, path)
        fields = root.section('plant') if root.has('plant') else root
        return cls.from_settings(parse(PlantSettings, fields, {'n': n, 'm': m}))

    @classmethod
    def from_settings(cls, settings: PlantSettings) -> 'PlantConfig':
        integ, truth, reset, sensors = settings.integration, settings.truth, settings.reset, settings.sensors
        offsets, coulomb = truth.attachment_offsets, truth.coulomb_friction
        joint, motor, cell = sensors.joint_encoder, sensors.motor_encoder, sensors.load_cell
        return cls(
            substep=integ.substep, max_interval=integ.max_interval, max_angle=integ.max_angle,
            attachment_offset=offsets.range, attachment_seed=offsets.seed,
            capstan_friction=truth.capstan_friction, viscous_friction=truth.viscous_friction,
            capstan_sliding=truth.capstan_direction == 'sliding', stiction_speed=truth.stiction_speed,
            coulomb_torque=coulomb.torque, coulomb_velocity=coulomb.velocity_scale,
            cable_stiffness=truth.cable_stiffness, cable_damping=truth.cable_damping,
            slider_damping=truth.slider_damping,
            pretension=reset.pretension, min_pretension=reset.min_pretension,
            joint_counts=joint.counts_per_rev, joint_noise=joint.noise_counts,
            motor_counts=motor.counts_per_rev, motor_noise=motor.noise_counts,
            motor_velocity_window=motor.velocity_window,
            load_cell_resolution=cell.resolution, load_cell_noise=cell.noise,
            seed=settings.seed, torque_constant=truth.torque_constant, screw_lead=truth.screw_lead,
            joint_zero_offset=joint.zero_offset, load_cell_bias=cell.bias, load_cell_scale=cell.scale,
        )


def perturbed_robot_config(robot_config: dict, cfg: PlantConfig, rng: np.random.Generator,
                           plane_axes: tuple[int, int]) -> dict:
    """The true robot's config: the nominal one with the plant's perturbations applied.

    Inertial parameters stay the config's Table 2 values.  Every attachment point moves by
    an independent uniform offset in [-r, r] along each in-plane axis (mounting tolerance of
    eyelets and guides); mu and F are replaced by the true values."""
    data = copy.deepcopy(robot_config)
    for cable in data['cables']['routing']:
        for point in cable['points']:
            xyz = [float(v) for v in point['xyz']]
            for axis in plane_axes:
                xyz[axis] += float(rng.uniform(-cfg.attachment_offset, cfg.attachment_offset))
            point['xyz'] = xyz
    data['cables']['friction_coefficient'] = cfg.capstan_friction
    friction = data['robot'].setdefault('viscous_friction', {})
    friction['coefficients'] = [float(v) for v in cfg.viscous_friction]
    if not np.allclose(cfg.viscous_friction, cfg.viscous_friction[0]):
        friction['parameters'] = 'per_joint'
    if cfg.slider_damping is not None:
        data['drive']['slider_damping'] = [float(v) for v in cfg.slider_damping]
    return data
