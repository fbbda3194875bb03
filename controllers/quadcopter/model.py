"""The quadcopter controllers' own nominal model of (53) and rotor convention (paper section 4.2).

Model (53), in the controller's own copy of the rotor convention (:func:`mixing`), with
p, q, r the Euler-angle rates and L_v = Lx/Lz, L_r = Ly/Lz the virtual inputs:

    x'' = (b/m) Lx U1 = L_v (g + z''),   y'' = L_r (g + z''),   z'' = (b/m) Lz U1 - g
    phi'' = Jx1 q Omega_bar + Jx2 q r + Jx3 U2,   theta'' = Jy1 p Omega_bar + Jy2 p r + Jy3 U3
    psi'' = Jz2 p q + Jz3 U4
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import require
from ..interval import NON_NEGATIVE, POSITIVE, check_value

__all__ = ["State", "NOMINAL_RANGES", "QuadcopterModel", "mixing", "inverse_mixing", "RotorLimits"]

State = tuple[float, ...]  # (x, y, z, vx, vy, vz, phi, theta, psi, p, q, r)


NOMINAL_RANGES = {"m": POSITIVE, "Ix": POSITIVE, "Iy": POSITIVE, "Iz": POSITIVE, "b": POSITIVE, "l": POSITIVE,
                  "d": POSITIVE, "Jr": NON_NEGATIVE, "g": POSITIVE}
"""The valid range of each field of :class:`QuadcopterModel`, in field order, the FMU parameter ``<field>_nom``: the
one declaration, which the controllers' parameter table (``controllers.quadcopter.params``) and the model's own
check read; ``quadcopter_law`` builds the model from resolve's checked values without checking again."""


@dataclass(frozen=True)
class QuadcopterModel:
    """The controller's own nominal model of (53), separate from the plant's true values.

    Attributes:
        m: mass [kg], > 0.
        Ix: inertia about body x [kg m^2], > 0.
        Iy: inertia about body y [kg m^2], > 0.
        Iz: inertia about body z [kg m^2], > 0.
        b: thrust coefficient [N s^2], > 0.
        l: arm length [m], > 0.
        d: drag (yaw torque) coefficient [N m s^2], > 0 (the psi law divides by it).
        Jr: rotor inertia [kg m^2], >= 0.
        g: gravitational acceleration [m/s^2], > 0.
    """

    m: float = 0.650
    Ix: float = 7.5e-3
    Iy: float = 7.5e-3
    Iz: float = 7.5e-3
    b: float = 3.13e-5
    l: float = 0.23
    d: float = 7.5e-7
    Jr: float = 6e-5
    g: float = 9.81

    def __post_init__(self) -> None:
        for name, valid in NOMINAL_RANGES.items():
            check_value(f"{name}_nom", getattr(self, name), valid)

    @property
    def bm(self) -> float:
        """b/m of (53)."""
        return self.b / self.m

    @property
    def J(self) -> tuple[float, float, float, float, float, float, float, float]:
        """(Jx1, Jx2, Jx3, Jy1, Jy2, Jy3, Jz2, Jz3) of (53) in the convention of :func:`mixing`.

        Jz3 = d/Iz (U4 is a sum of squared speeds, so the drag factor multiplies it); the
        gyroscopic torque of the rotors' momentum Jr Omega_bar e_z is Jr Omega_bar (-q, p, 0),
        so Jx1 = -Jr/Ix and Jy1 = +Jr/Iy, the printed signs reversed for this spin sense.
        """
        Ix, Iy, Iz, bl = self.Ix, self.Iy, self.Iz, self.b * self.l
        return (-self.Jr / Ix, (Iy - Iz) / Ix, bl / Ix, self.Jr / Iy, (Iz - Ix) / Iy, bl / Iy,
                (Ix - Iy) / Iz, self.d / Iz)


def mixing(w: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    """(U1, U2, U3, U4) [rad^2/s^2] of rotor speeds w1..w4, as printed after (53).

    U1 = sum w_i^2, U2 = w4^2 - w2^2, U3 = w1^2 - w3^2, U4 = sum (-1)^i w_i^2; rotors 1 and 3
    spin about +z, so Omega_bar = w1 - w2 + w3 - w4. The controller's own copy of the plant's
    convention (controllers/ imports nothing outside itself); a test checks the two agree.
    """
    s1, s2, s3, s4 = (wi * wi for wi in w)
    return (s1 + s2 + s3 + s4, s4 - s2, s1 - s3, s2 + s4 - s1 - s3)


def inverse_mixing(U: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    """Squared rotor speeds (w1^2, .., w4^2) that give U exactly (may be negative: unreachable)."""
    U1, U2, U3, U4 = U
    odd, even = 0.25 * (U1 - U4), 0.25 * (U1 + U4)  # means of (w1^2, w3^2) and of (w2^2, w4^2)
    return (odd + 0.5 * U3, even - 0.5 * U2, odd - 0.5 * U3, even + 0.5 * U2)


@dataclass(frozen=True)
class RotorLimits:
    """Rotor-speed limits w_min <= w_i <= w_max.

    Attributes:
        w_min: lowest rotor speed [rad/s], >= 0.
        w_max: highest rotor speed [rad/s], > w_min.
    """

    w_min: float = 0.0
    w_max: float = 400.0

    def __post_init__(self) -> None:
        require("w_min", self.w_min, self.w_min >= 0.0, ">= 0")
        require("w_max", self.w_max, self.w_max > self.w_min, f"> w_min = {self.w_min!r}")

    def speeds(self, U: tuple[float, float, float, float]) -> tuple[tuple[float, float, float, float], int]:
        """Rotor speeds for U through :func:`inverse_mixing`, clipped; and how many were clipped."""
        lo, hi = self.w_min**2, self.w_max**2
        squares = inverse_mixing(U)
        clipped = tuple(min(max(s, lo), hi) for s in squares)
        return tuple(math.sqrt(s) for s in clipped), sum(c != s for c, s in zip(clipped, squares))
