"""Cart-pendulum: a uniform rod of half-length l on a cart driven by a horizontal force (paper (42)).

State (x, v, theta, omega): cart position [m], cart velocity [m/s], rod angle from the upright
[rad] (positive when the rod's top is at larger x), rod angular velocity [rad/s]. Input: the
force F [N] on the cart. Any state is valid: the rod may fall over and swing through the bottom.

The equations come from the Lagrangian of the rod on the cart, with the rod's inertia about
its centre m l^2 / 3 (uniform rod of length 2l, which is where the 4/3 of (42) comes from):

    [ M + m         m l cos(theta) ] [ x''     ]   [ F + d(t) + m l omega^2 sin(theta) - c_x v ]
    [ m l cos(theta)  4/3 m l^2    ] [ theta'' ] = [ m g l sin(theta) - c_theta omega + tau_d(t) ]

with determinant m l^2 rho(theta), rho = 4/3 (M + m) - m cos^2(theta) > 0. Without friction this
is (42) exactly, with U = F + d(t) + m l omega^2 sin(theta). The paper's J never enters (docs/paper.md).
The matched disturbance is d(t) = A sin(2 pi f t), so f = 0 means no disturbance; the
unmatched one is a torque at the pivot, tau_d(t) = A_p sin(2 pi f_p t), which acts on the
unactuated coordinate and so cannot be cancelled through F directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from fmus.validation import FINITE, NON_NEGATIVE, POSITIVE, check_fields

__all__ = ["RANGES", "CartPendulumParams", "dynamics", "energy"]

RANGES = {
    "M": POSITIVE, "m": POSITIVE, "l": POSITIVE, "g": NON_NEGATIVE,
    "friction_cart": NON_NEGATIVE, "friction_pivot": NON_NEGATIVE,
    "disturbance_amplitude": FINITE, "disturbance_frequency": NON_NEGATIVE,
    "pivot_disturbance_amplitude": FINITE, "pivot_disturbance_frequency": NON_NEGATIVE,
}
"""Each parameter's valid range: the dataclass's check and the plant FMU's min/max (fmus/cart_pendulum/plant.py)."""


@dataclass(frozen=True)
class CartPendulumParams:
    """Physical parameters of the cart-pendulum; defaults from section 4.1.1 of the paper.

    Raises:
        ParameterError: (a ValueError) naming the first parameter outside its range.
    """

    M: float = 2.5  # cart mass [kg], > 0
    m: float = 0.23  # rod mass [kg], > 0
    l: float = 0.36  # rod half-length, pivot to centre of mass [m], > 0
    g: float = 9.81  # gravitational acceleration [m/s^2], >= 0
    friction_cart: float = 0.0  # viscous friction on the cart [N s/m], >= 0
    friction_pivot: float = 0.0  # viscous friction at the pivot [N m s/rad], >= 0
    disturbance_amplitude: float = 0.0  # amplitude A of the force disturbance [N]
    disturbance_frequency: float = 0.0  # frequency f of the force disturbance [Hz], >= 0
    pivot_disturbance_amplitude: float = 0.0  # amplitude A_p of the pivot torque disturbance [N m]
    pivot_disturbance_frequency: float = 0.0  # frequency f_p of the pivot torque disturbance [Hz], >= 0

    def __post_init__(self) -> None:
        check_fields(self, RANGES)

    @property
    def pivot_inertia(self) -> float:
        """Rod's moment of inertia about the pivot, 4/3 m l^2 [kg m^2]."""
        return 4.0 / 3.0 * self.m * self.l**2

    def disturbance(self, t: float) -> float:
        """Matched force disturbance A sin(2 pi f t) [N] at time ``t`` [s]."""
        return self.disturbance_amplitude * math.sin(2.0 * math.pi * self.disturbance_frequency * t)

    def pivot_disturbance(self, t: float) -> float:
        """Unmatched torque disturbance A_p sin(2 pi f_p t) [N m] at the pivot at time ``t`` [s]."""
        return self.pivot_disturbance_amplitude * math.sin(2.0 * math.pi * self.pivot_disturbance_frequency * t)


def dynamics(t: float, state: Sequence[float], u: float, params: CartPendulumParams) -> tuple[float, float, float, float]:
    """State derivative of the cart-pendulum (42), with friction and the matched and unmatched disturbances.

    Args:
        t: time [s] (enters through the disturbances only).
        state: (x, v, theta, omega).
        u: force F on the cart [N].
        params: physical parameters.

    Returns:
        (v, x'', omega, theta'').
    """
    x, v, theta, omega = state
    M, m, l, g = params.M, params.m, params.l, params.g
    sin_t, cos_t = math.sin(theta), math.cos(theta)
    force = u + params.disturbance(t) + m * l * omega * omega * sin_t - params.friction_cart * v
    torque = m * g * l * sin_t - params.friction_pivot * omega + params.pivot_disturbance(t)
    m11, m12, m22 = M + m, m * l * cos_t, params.pivot_inertia
    det = m11 * m22 - m12 * m12  # = m l^2 rho(theta) >= m l^2 (4/3 M + m/3) > 0
    x_dd = (m22 * force - m12 * torque) / det
    theta_dd = (m11 * torque - m12 * force) / det
    return (v, x_dd, omega, theta_dd)


def energy(state: Sequence[float], params: CartPendulumParams) -> float:
    """Total mechanical energy [J]: kinetic energy plus m g l cos(theta) (zero at the pivot's height).

    Args:
        state: (x, v, theta, omega).
        params: physical parameters.
    """
    x, v, theta, omega = state
    M, m, l = params.M, params.m, params.l
    kinetic = 0.5 * (M + m) * v * v + m * l * math.cos(theta) * v * omega + 0.5 * params.pivot_inertia * omega * omega
    return kinetic + m * params.g * l * math.cos(theta)
