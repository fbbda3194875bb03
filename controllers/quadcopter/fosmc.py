"""The quadcopter FOSMC baseline: fractional-order sliding mode on the NSTSMC's channels.

Baseline (representative of [31], whose law the paper does not print): fractional-order
SMC, s = e' + lambda D^(alpha-1) e with Grunwald-Letnikov memory, on the same channels;
x and y ask for accelerations, mapped through the same clamp to attitude commands that
inner fractional-order loops on phi and theta track (command rates taken as zero).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from ..errors import require
from ..fractional import GrunwaldLetnikov
from ..interval import AT_LEAST_ONE, NON_NEGATIVE, POSITIVE, Interval, check_value
from .law import ChannelDemand, HorizontalDemand, soft_clamp
from .model import State
from .reference import FlightSample

__all__ = ["FRACTIONAL_RANGES", "FractionalGains", "FractionalChannel", "CascadeTerms", "CascadeHorizontal"]


FRACTIONAL_RANGES = {"lam": ("lambda_{}", POSITIVE), "k": ("k_{}", NON_NEGATIVE), "K": ("K_{}", POSITIVE),
                     "boundary": ("boundary_{}", POSITIVE), "alpha": ("fo_alpha", Interval(0.0, 1.0)),
                     "memory": ("fo_memory", AT_LEAST_ONE)}
"""Each field of :class:`FractionalGains` (but ``name``): its FMU parameter (``{}``: the channel) and valid range, the one
declaration, which the FOSMC's parameter table (``controllers.quadcopter.params``) and the gains' own check read;
``quadcopter_law`` builds the gains from resolve's checked values without checking again."""


@dataclass(frozen=True)
class FractionalGains:
    """One channel of the fractional-order SMC: s = e' + lam D^(alpha-1) e.

    s' = -k s - K sat(s/boundary) is what the channel asks for.

    Attributes:
        lam: surface gain [1/s^alpha], > 0.
        k: proportional reaching gain [1/s], >= 0.
        K: switching gain [unit of e''], > 0.
        boundary: boundary-layer half-width of sat [unit of e'], > 0.
        alpha: fractional order, in (0, 1).
        memory: Grunwald-Letnikov memory [samples], >= 1.
        name: channel name for error messages (``lambda_<name>``, ...).
    """

    lam: float
    k: float
    K: float
    boundary: float
    alpha: float
    memory: int
    name: str = ""

    def __post_init__(self) -> None:
        for field, (parameter, valid) in FRACTIONAL_RANGES.items():
            check_value(parameter.format(self.name), getattr(self, field), valid)
        require("fo_memory", self.memory, self.memory == int(self.memory), "an integer")  # an FMU's is an Integer


class FractionalChannel:
    """A channel of the fractional-order SMC; its Grunwald-Letnikov memory advances per call."""

    def __init__(self, gains: FractionalGains) -> None:
        self.gains = gains
        self._gl = GrunwaldLetnikov((gains.alpha - 1.0, gains.alpha), int(gains.memory))

    def demand(self, e: float, de: float, dt: float) -> ChannelDemand:
        """s = e' + lam D^(alpha-1) e; e'' = -k s - K sat(s/boundary) - lam D^alpha e makes s' follow."""
        g = self.gains
        integral, derivative = self._gl.step(e, dt)
        s = de + g.lam * integral
        return ChannelDemand(s, -g.k * s - g.K * max(-1.0, min(1.0, s / g.boundary)) - g.lam * derivative)


class CascadeTerms(NamedTuple):
    """Diagnostics of the FOSMC's horizontal cascade."""

    s_x: float
    s_y: float
    s_phi: float
    s_theta: float
    phi_cmd: float
    theta_cmd: float


class CascadeHorizontal:
    """FOSMC of x-theta and y-phi: outer loops ask for accelerations, inner loops track the tilt.

    x'' = L_v (g + z''): the demanded accelerations, clamped as in the NSTSMC and divided by
    g + z*'', are the virtual inputs (L_v, L_r), inverted to (theta_cmd, phi_cmd); the inner
    loops treat the commands as constant (their rates are left to the switching gain).
    """

    def __init__(self, g: float, x: FractionalGains, y: FractionalGains, phi_: FractionalGains,
                 theta: FractionalGains, a_max: float) -> None:
        require("a_max", a_max, a_max > 0.0, "> 0")
        self.g, self.a_max = g, a_max
        self._x, self._y = FractionalChannel(x), FractionalChannel(y)
        self._phi, self._theta = FractionalChannel(phi_), FractionalChannel(theta)

    def demand(self, state: State, ref: FlightSample, psi_dd: float, dt: float) -> HorizontalDemand:
        """Outer, then inner fractional-order loops; advances all four memories."""
        x, y, _, vx, vy, _, phi_, theta, psi, p, q, _ = state
        sx = self._x.demand(x - ref.x[0], vx - ref.x[1], dt)
        sy = self._y.demand(y - ref.y[0], vy - ref.y[1], dt)
        G = self.g + ref.z[2]
        lv = soft_clamp(ref.x[2] + sx.accel, self.a_max).value / G
        lr = soft_clamp(ref.y[2] + sy.accel, self.a_max).value / G
        c, s = math.cos(psi), math.sin(psi)
        theta_cmd = math.atan(c * lv + s * lr)  # (tan(theta), -tan(phi)/cos(theta)) = Rot(-psi) (L_v, L_r)
        phi_cmd = math.atan((s * lv - c * lr) * math.cos(theta_cmd))
        st = self._theta.demand(theta - theta_cmd, q, dt)
        sp = self._phi.demand(phi_ - phi_cmd, p, dt)
        return HorizontalDemand(st.accel, sp.accel, st.sliding, sp.sliding,
                                CascadeTerms(sx.sliding, sy.sliding, sp.sliding, st.sliding, phi_cmd, theta_cmd))
