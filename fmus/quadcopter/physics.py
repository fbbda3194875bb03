"""Quadcopter: the 12-state attitude/position model (53) of section 4.2.1, and its rotor convention.

State (x, y, z, vx, vy, vz, phi, theta, psi, p, q, r): position [m] (z up), velocity [m/s],
roll, pitch, yaw (Z-Y-X Euler angles) [rad] and, as in (53), their rates p = phi',
q = theta', r = psi' [rad/s] (not body rates). Input: rotor speeds w1..w4 [rad/s].

Rotor convention (the controllers use the same one through :func:`mixing` and
:func:`inverse_mixing`; U1..U4 are in rad^2/s^2, the paper's units):

    U1 = w1^2 + w2^2 + w3^2 + w4^2       total thrust b U1 along body z
    U2 = w4^2 - w2^2                     roll torque  b l U2:  rotor 4 on body +y, rotor 2 on -y
    U3 = w1^2 - w3^2                     pitch torque b l U3:  rotor 1 on body -x, rotor 3 on +x
    U4 = -w1^2 + w2^2 - w3^2 + w4^2      yaw torque   d U4 (drag reaction of the rotors)
    Omega_bar = w1 - w2 + w3 - w4        net rotor speed about body +z

Rotors 1 and 3 spin about +z (anticlockwise seen from above), 2 and 4 about -z: a rotor's drag
reaction on the frame opposes its spin, which is the sign pattern of U4. The equations (53):

    x'' = (b/m) Lx U1,  y'' = (b/m) Ly U1,  z'' = (b/m) Lz U1 - g
    phi''   = Jx1 q Omega_bar + Jx2 q r + Jx3 U2
    theta'' = Jy1 p Omega_bar + Jy2 p r + Jy3 U3
    psi''   = Jz2 p q + Jz3 U4

with Lx = sin(phi) sin(psi) + cos(phi) sin(theta) cos(psi), Ly = cos(phi) sin(theta) sin(psi) -
sin(phi) cos(psi), Lz = cos(phi) cos(theta) (docs/paper.md: the printed Lx has a typo), and the J
constants after (53), Jx2 = (Iy - Iz)/Ix, Jy2 = (Iz - Ix)/Iy, Jz2 = (Ix - Iy)/Iz, Jx3 = b l/Ix,
Jy3 = b l/Iy, except two, which follow from this convention and not from the print:

- Jz3 = d/Iz, not 1/Iz: U4 as printed is a sum of squared speeds, so the drag factor d must
  multiply it (docs/paper.md).
- Jx1 = -Jr/Ix and Jy1 = +Jr/Iy, the printed signs reversed: the rotors' angular momentum
  h = Jr Omega_bar e_z gives the frame the gyroscopic torque -omega x h = Jr Omega_bar (-q, p, 0),
  and with U4 as printed the rotors that spin about +z are 1 and 3. The printed signs
  belong to the opposite spin sense, which would flip the sign of the yaw torque.

The disturbance Delta = K sin(2 pi t) of section 4.2.3 is added to each channel's
acceleration, with its own amplitude K per channel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from fmus.validation import FINITE, NON_NEGATIVE, POSITIVE, check_fields

__all__ = ["QuadcopterParams", "dynamics", "mixing", "inverse_mixing"]


@dataclass(frozen=True)
class QuadcopterParams:
    """Physical parameters of the quadcopter; defaults from section 4.2.3 (Jr from docs/paper.md).

    Raises:
        ParameterError: (a ValueError) naming the first parameter outside its range.
    """

    b: float = 3.13e-5  # thrust coefficient, rotor thrust b w^2 [N s^2], > 0
    l: float = 0.23  # arm length, centre to rotor axis [m], > 0
    m: float = 0.650  # mass [kg], > 0
    Ix: float = 7.5e-3  # moment of inertia about body x [kg m^2], > 0
    Iy: float = 7.5e-3  # moment of inertia about body y [kg m^2], > 0
    Iz: float = 7.5e-3  # moment of inertia about body z [kg m^2], > 0
    d: float = 7.5e-7  # drag (yaw torque) coefficient [N m s^2], >= 0
    Jr: float = 6e-5  # rotor moment of inertia [kg m^2], >= 0
    g: float = 9.81  # gravitational acceleration [m/s^2], >= 0
    K_x: float = 0.0  # disturbance amplitude on x'' [m/s^2]
    K_y: float = 0.0  # disturbance amplitude on y'' [m/s^2]
    K_z: float = 0.0  # disturbance amplitude on z'' [m/s^2]
    K_phi: float = 0.0  # disturbance amplitude on phi'' [rad/s^2]
    K_theta: float = 0.0  # disturbance amplitude on theta'' [rad/s^2]
    K_psi: float = 0.0  # disturbance amplitude on psi'' [rad/s^2]

    def __post_init__(self) -> None:
        check_fields(self, {
            "b": POSITIVE, "l": POSITIVE, "m": POSITIVE, "Ix": POSITIVE, "Iy": POSITIVE, "Iz": POSITIVE,
            "d": NON_NEGATIVE, "Jr": NON_NEGATIVE, "g": NON_NEGATIVE,
            "K_x": FINITE, "K_y": FINITE, "K_z": FINITE, "K_phi": FINITE, "K_theta": FINITE, "K_psi": FINITE,
        })

    @property
    def bm(self) -> float:
        """b/m [m/rad^2], thrust acceleration per unit U1 (53)."""
        return self.b / self.m

    @property
    def Jx1(self) -> float:
        """Gyroscopic gain of roll, -Jr/Ix [1] (sign: see the module docstring)."""
        return -self.Jr / self.Ix

    @property
    def Jx2(self) -> float:
        """(Iy - Iz)/Ix [1] (53)."""
        return (self.Iy - self.Iz) / self.Ix

    @property
    def Jx3(self) -> float:
        """b l/Ix [1/rad^2] (53)."""
        return self.b * self.l / self.Ix

    @property
    def Jy1(self) -> float:
        """Gyroscopic gain of pitch, +Jr/Iy [1] (sign: see the module docstring)."""
        return self.Jr / self.Iy

    @property
    def Jy2(self) -> float:
        """(Iz - Ix)/Iy [1] (53)."""
        return (self.Iz - self.Ix) / self.Iy

    @property
    def Jy3(self) -> float:
        """b l/Iy [1/rad^2] (53)."""
        return self.b * self.l / self.Iy

    @property
    def Jz2(self) -> float:
        """(Ix - Iy)/Iz [1] (53)."""
        return (self.Ix - self.Iy) / self.Iz

    @property
    def Jz3(self) -> float:
        """d/Iz [1/rad^2]: the drag factor that the printed 1/Iz leaves out (53)."""
        return self.d / self.Iz

    @property
    def hover_speed(self) -> float:
        """Rotor speed [rad/s] at which four equal rotors carry the weight: sqrt(m g / (4 b))."""
        return math.sqrt(self.m * self.g / (4.0 * self.b))


def mixing(w1: float, w2: float, w3: float, w4: float) -> tuple[float, float, float, float]:
    """The paper's inputs (U1, U2, U3, U4) [rad^2/s^2] of rotor speeds w1..w4 [rad/s].

    Args:
        w1: speed of rotor 1 [rad/s]; likewise ``w2``, ``w3``, ``w4``.
    """
    s1, s2, s3, s4 = w1 * w1, w2 * w2, w3 * w3, w4 * w4
    return (s1 + s2 + s3 + s4, s4 - s2, s1 - s3, s2 + s4 - s1 - s3)


def inverse_mixing(U1: float, U2: float, U3: float, U4: float) -> tuple[float, float, float, float]:
    """Squared rotor speeds (w1^2, w2^2, w3^2, w4^2) [rad^2/s^2] that give (U1, U2, U3, U4).

    A negative entry means the demand is not reachable with real rotors; clipping it is the
    caller's choice.

    Args:
        U1: total of the squared speeds [rad^2/s^2]; likewise ``U2``, ``U3``, ``U4`` (module docstring).
    """
    odd = 0.25 * (U1 - U4)  # mean of w1^2 and w3^2
    even = 0.25 * (U1 + U4)  # mean of w2^2 and w4^2
    return (odd + 0.5 * U3, even - 0.5 * U2, odd - 0.5 * U3, even + 0.5 * U2)


def dynamics(t: float, state: Sequence[float], u: Sequence[float], params: QuadcopterParams) -> tuple[float, ...]:
    """State derivative of the quadcopter (53) in the rotor convention of this module.

    Args:
        t: time [s] (enters through the disturbance only).
        state: (x, y, z, vx, vy, vz, phi, theta, psi, p, q, r).
        u: rotor speeds (w1, w2, w3, w4) [rad/s].
        params: physical parameters.

    Returns:
        The derivative of ``state``, in the same order.
    """
    x, y, z, vx, vy, vz, phi, theta, psi, p, q, r = state
    w1, w2, w3, w4 = u
    U1, U2, U3, U4 = mixing(w1, w2, w3, w4)
    omega_bar = w1 - w2 + w3 - w4
    s_phi, c_phi = math.sin(phi), math.cos(phi)
    s_theta, c_theta = math.sin(theta), math.cos(theta)
    s_psi, c_psi = math.sin(psi), math.cos(psi)
    thrust = params.bm * U1
    wave = math.sin(2.0 * math.pi * t)
    return (
        vx,
        vy,
        vz,
        (s_phi * s_psi + c_phi * s_theta * c_psi) * thrust + params.K_x * wave,
        (c_phi * s_theta * s_psi - s_phi * c_psi) * thrust + params.K_y * wave,
        c_phi * c_theta * thrust - params.g + params.K_z * wave,
        p,
        q,
        r,
        params.Jx1 * q * omega_bar + params.Jx2 * q * r + params.Jx3 * U2 + params.K_phi * wave,
        params.Jy1 * p * omega_bar + params.Jy2 * p * r + params.Jy3 * U3 + params.K_theta * wave,
        params.Jz2 * p * q + params.Jz3 * U4 + params.K_psi * wave,
    )
