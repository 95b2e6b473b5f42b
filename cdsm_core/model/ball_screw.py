"""Ball-screw drives between the motors and the cables (section 2.2, (8)-(9)).

tau_m = D tau0 + tau_f (8),
tau_f = J_m theta_m'' + J_s theta_s'' - D (M_T x_T'' + C_T x_T') (9).

The screw is rigidly coupled to the motor (theta_s = theta_m) and the slider
moves x_T = -D theta_m: the sign under which (9) as printed holds, i.e. a
positive motor turn winds the cable in and the slider's inertia and damping
add to the motor load.  Everything is diagonal, so drives are held as vectors.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdsm_core.config import Fields, parse, setting


@dataclass(frozen=True, kw_only=True)
class BallScrewDrive:
    """robot.yaml ``drive``: one ball-screw drive per cable (one value: every drive)."""

    lead: np.ndarray = setting('D_ii of (8): lead / 2 pi', 'm/rad', kind='vector', length='m', positive=True)
    motor_inertia: np.ndarray = setting('J_m,ii', 'kg m^2', kind='vector', length='m', positive=True)
    screw_inertia: np.ndarray = setting('J_s,ii', 'kg m^2', kind='vector', length='m', nonnegative=True)
    slider_mass: np.ndarray = setting('M_T,ii', 'kg', kind='vector', length='m', nonnegative=True)
    slider_damping: np.ndarray = setting('C_T,ii of (9)', 'N s/m', kind='vector', length='m', nonnegative=True)
    torque_limit: np.ndarray = setting('|tau_m| bound of the motor', 'N m', kind='vector', length='m',
                                       positive=True)

    @classmethod
    def from_fields(cls, fields: Fields, m: int) -> 'BallScrewDrive':
        return parse(cls, fields, {'m': m})

    @property
    def D(self) -> np.ndarray:
        """The diagonal matrix D of (8)."""
        return np.diag(self.lead)

    @property
    def rotor_inertia(self) -> np.ndarray:
        """Everything that turns with the motor plus the slider seen through the screw [kg m^2]."""
        return self.motor_inertia + self.screw_inertia + self.lead ** 2 * self.slider_mass

    @property
    def reflected_mass(self) -> np.ndarray:
        """(J_m + J_s) / D^2 + M_T: the mass the cable feels at the slider [kg] (~40.9 kg for Table 2)."""
        return (self.motor_inertia + self.screw_inertia) / self.lead ** 2 + self.slider_mass

    def friction_torque(self, ddtheta_m, dtheta_m) -> np.ndarray:
        """tau_f of (9) for motor acceleration and velocity (x_T = -D theta_m)."""
        ddtheta_m = np.asarray(ddtheta_m, float)
        dtheta_m = np.asarray(dtheta_m, float)
        ddx = -self.lead * ddtheta_m
        dx = -self.lead * dtheta_m
        return (self.motor_inertia * ddtheta_m + self.screw_inertia * ddtheta_m
                - self.lead * (self.slider_mass * ddx + self.slider_damping * dx))

    def motor_torque(self, tau0, ddtheta_m, dtheta_m) -> np.ndarray:
        """(8): the motor torque that holds cable input tension tau0 during the given motion."""
        return self.lead * np.asarray(tau0, float) + self.friction_torque(ddtheta_m, dtheta_m)

    def motor_acceleration(self, tau_m, tau0, dtheta_m) -> np.ndarray:
        """(8)-(9) solved for theta_m'': the drive's equation of motion."""
        damping = self.lead ** 2 * self.slider_damping * np.asarray(dtheta_m, float)
        return (np.asarray(tau_m, float) - self.lead * np.asarray(tau0, float) - damping) / self.rotor_inertia
