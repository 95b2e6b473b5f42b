"""robot.yaml: its schema (cdsm_core/config.py: parse) and the :class:`Robot` built from it.

The values and their reasons live in config/robot.yaml; the model in cdsm_core/model/robot.py."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cdsm_core.config import ConfigError, Fields, load_yaml, parse, setting
from cdsm_core.model.ball_screw import BallScrewDrive
from cdsm_core.model.cables import CableModel, CableSettings
from cdsm_core.model.robot import AXES, EndEffector, JointLimits, LinkSpec, Robot


@dataclass(frozen=True, kw_only=True)
class InertiaSettings:
    """Rotational inertia about the centre of mass, in the link frame (positive definite)."""

    ixx: float = setting('I_xx', 'kg m^2')
    iyy: float = setting('I_yy', 'kg m^2')
    izz: float = setting('I_zz', 'kg m^2')
    ixy: float = setting('I_xy', 'kg m^2', default=0.0)
    ixz: float = setting('I_xz', 'kg m^2', default=0.0)
    iyz: float = setting('I_yz', 'kg m^2', default=0.0)

    @property
    def matrix(self) -> np.ndarray:
        return np.array([[self.ixx, self.ixy, self.ixz], [self.ixy, self.iyy, self.iyz],
                         [self.ixz, self.iyz, self.izz]])

    def check(self, fields: Fields) -> None:
        eigenvalues = np.linalg.eigvalsh(self.matrix)
        if eigenvalues[0] <= 0.0:
            raise ConfigError(fields.prefix, f'must be positive definite (eigenvalues '
                                             f'{np.round(eigenvalues, 6).tolist()})', fields.path)


@dataclass(frozen=True, kw_only=True)
class OriginSettings:
    xyz: np.ndarray = setting("the joint's position in the parent frame", 'm', kind='vector', length=3,
                              default=[0.0, 0.0, 0.0])
    rpy: np.ndarray = setting("the joint frame's roll, pitch, yaw in the parent frame", 'rad', kind='vector',
                              length=3, default=[0.0, 0.0, 0.0])


@dataclass(frozen=True, kw_only=True)
class JointLimitSettings:
    """A joint's range and rate limits: required, so every robot states what its arm may do
    (the trajectory acceptance, cdsm_core/control/trajectory_acceptance.py, and the URDF)."""

    lower: float = setting('lowest joint angle', 'rad')
    upper: float = setting('highest joint angle', 'rad')
    velocity: float = setting("largest |q'| in either direction", 'rad/s', positive=True)
    acceleration: float = setting("largest |q''| in either direction", 'rad/s^2', positive=True)

    def check(self, fields: Fields) -> None:
        if self.upper <= self.lower:
            raise fields.error('upper', f'must exceed lower ({self.lower}), got {self.upper}')


@dataclass(frozen=True, kw_only=True)
class JointSettings:
    axis: str = setting('revolute axis of the joint frame', kind='string', choices=tuple(AXES))
    origin: OriginSettings = setting('the joint frame', kind='section', schema=OriginSettings,
                                     default=OriginSettings())
    limits: JointLimitSettings = setting('range and rate limits of the joint', kind='section',
                                         schema=JointLimitSettings)


@dataclass(frozen=True, kw_only=True)
class LinkSettings:
    name: str = setting('link name (unique)', kind='string')
    joint: JointSettings = setting('the joint that moves this link', kind='section', schema=JointSettings)
    mass: float = setting('link mass', 'kg', positive=True)
    com: np.ndarray = setting('centre of mass in the link frame', 'm', kind='vector', length=3)
    inertia: InertiaSettings = setting('inertia about the centre of mass', kind='section', schema=InertiaSettings)


@dataclass(frozen=True, kw_only=True)
class FrictionSettings:
    coefficients: np.ndarray = setting('viscous joint friction F_ii of (1)', 'N m s/rad', kind='vector',
                                       length='n', nonnegative=True)
    parameters: str = setting('shared: one friction parameter in pi for all joints; per_joint: one each',
                              kind='string', choices=('shared', 'per_joint'), default='shared')

    def check(self, fields: Fields) -> None:
        if self.parameters == 'shared' and not np.allclose(self.coefficients, self.coefficients[0]):
            raise fields.error('coefficients', 'parameters: shared needs one value for every joint')


@dataclass(frozen=True, kw_only=True)
class EndEffectorSettings:
    link: str = setting('the link that carries the tool (the plug)', kind='string')
    xyz: np.ndarray = setting('tool point in that link frame', 'm', kind='vector', length=3)
    approach_axis: np.ndarray = setting("the plug's central axis in the link frame (normalised)",
                                        kind='vector', length=3, default=[0.0, 0.0, -1.0])

    def check(self, fields: Fields) -> None:
        if np.linalg.norm(self.approach_axis) < 1e-9:
            raise fields.error('approach_axis', 'must be a non-zero vector')


@dataclass(frozen=True, kw_only=True)
class RobotSettings:
    """robot.yaml ``robot``: the links, gravity, joint friction and the tool."""

    name: str = setting('robot name', kind='string', default='cdsm')
    gravity: np.ndarray = setting('gravity in the base frame', 'm/s^2', kind='vector', length=3,
                                  default=[0.0, 0.0, -9.81])
    links: tuple = setting('links from the base outwards (at least one)', kind='sections', schema=LinkSettings)
    viscous_friction: FrictionSettings = setting('joint friction', kind='section', schema=FrictionSettings)
    end_effector: EndEffectorSettings = setting('the tool', kind='section', schema=EndEffectorSettings)


@dataclass(frozen=True, kw_only=True)
class RobotFile:
    """robot.yaml: three sections."""

    robot: RobotSettings = setting('links and tool', kind='section', schema=RobotSettings)
    cables: CableSettings = setting('cables: cdsm_core/model/cables.py CableSettings', kind='section',
                           schema=CableSettings)
    drive: BallScrewDrive = setting('drives: cdsm_core/model/ball_screw.py BallScrewDrive', kind='section',
                                    schema=BallScrewDrive)


def robot_from_dict(data: dict, source: str | Path | None = None) -> Robot:
    """Build a :class:`Robot` from an already-parsed config mapping (see config/robot.yaml),
    validated by :class:`RobotFile` (unknown keys refused naming file and field)."""
    root = Fields(data, source)
    robot_fields = root.section('robot')
    raw_links = robot_fields.raw('links')
    n = len(raw_links) if isinstance(raw_links, list) else 0
    raw_routing = root.section('cables').raw('routing', [])
    m = len(raw_routing) if isinstance(raw_routing, list) else 0
    settings = parse(RobotFile, root, {'n': n, 'm': m})
    robot = settings.robot
    if not robot.links:
        raise robot_fields.error('links', 'needs at least 1 entries, has 0')
    names = [link.name for link in robot.links]
    if len(set(names)) != len(names):
        raise robot_fields.error('links', f'link names must be unique, got {names}')
    links = [LinkSpec(name=link.name, axis=link.joint.axis, origin_xyz=link.joint.origin.xyz,
                      origin_rpy=link.joint.origin.rpy, mass=link.mass, com=link.com,
                      inertia=link.inertia.matrix) for link in robot.links]
    ee = robot.end_effector
    if ee.link not in names:
        raise robot_fields.section('end_effector').error('link', f'no link named {ee.link!r} '
                                                                 f'(links: {", ".join(names)})')
    end_effector = EndEffector(names.index(ee.link) + 1, ee.xyz,
                               ee.approach_axis / np.linalg.norm(ee.approach_axis))
    cables = CableModel.from_settings(settings.cables, root.section('cables'), ['base'] + names, n)
    limits = JointLimits(*(np.array([getattr(link.joint.limits, key) for link in robot.links])
                           for key in ('lower', 'upper', 'velocity', 'acceleration')))
    return Robot(links, robot.gravity, robot.viscous_friction.coefficients, robot.viscous_friction.parameters,
                 cables, settings.drive, end_effector, name=robot.name, source=str(source) if source else None,
                 joint_limits=limits)


def load_robot(path: str | Path) -> Robot:
    """Load a robot from a YAML file; any problem raises one ConfigError naming field and file."""
    return robot_from_dict(load_yaml(path), path)
