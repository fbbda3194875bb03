"""The quadcopter NSTSMC (paper (58)-(68)): fixed-time z and psi channels, nested x-theta and y-phi chains.

Which terms each NSTSMC law keeps, and what it leaves to the reaching law as disturbance:

- z (58), (59), (61): everything in (53); on the nominal model Upsilon_z' equals the
  reaching law exactly. Left out: only the disturbance K_z sin(2 pi t).
- psi (58)-(60): everything in (53), Jz2 p q included; exact likewise. Left out: K_psi sin(2 pi t).
- x-theta and y-phi (62)-(68): the regular form (56) writes v'' = g L_v for v = x - L_v z,
  which treats L_v as constant when differentiating (54) and so drops -L_v'' z - 2 L_v' z';
  tracking v instead of x would also leave an error L_v z (centimetres at a metre of
  altitude). These laws track x itself, with x'' = L_v (g + z'') exact: they keep the
  reference's part g + z*'' (known with two derivatives) and leave the z tracking error's
  part delta_x = L_v (z'' - z*'') = x'' - (g + z*'') L_v. (64) uses g + z*'' where the paper has g.
  On the nominal model Upsilon_2' - reaching = k_x delta_x exactly, with k_x =
  S'(a) (phi_1'(xi) + phi_2'(Upsilon_1)) + S''(a) a' (:attr:`AxisTerms.residual_gain`; S is
  the clamp below, a the demanded acceleration). The z law drives delta towards zero: its
  reaching law brings Upsilon_z to 0 in fixed time, and on Upsilon_z = 0 the error z - z*
  enters the rho band of its manifold (58) in fixed time and decays exponentially inside it
  (chi is linear there: docs/paper-reproduction.md (c)), so delta vanishes only
  asymptotically. An unmatched disturbance on x'' (the plant's K_x) lands in delta too and
  is only attenuated, while disturbances on theta'', phi'' enter Upsilon_2' where the input does.
- (67) holds phi'' and (68) theta'' as if known: each chain's second derivative of its
  virtual input contains both angular accelerations. They are solved together, a 2 x 2
  system whose matrix is the Jacobian of (theta, phi) -> (L_v, L_r); its determinant is
  -sec^2(phi) sec^3(theta), never zero, where (67) alone divides by dL_v/dtheta, which
  vanishes at psi = +-pi/2. psi'' in those derivatives is the one the psi law asks for
  (exact on the nominal model).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from ..errors import require
from ..fixed_time import FixedTimeGains, ReachingGains, phi, reaching_law
from .law import ChannelDemand, HorizontalDemand, soft_clamp
from .model import State
from .reference import FlightSample, Jet

__all__ = ["TiltJet", "tilt_jet", "AxisGains", "AxisTerms", "axis_terms", "FixedTimeChannel", "NestedHorizontal"]


class TiltJet(NamedTuple):
    """L_v = Lx/Lz and L_r = Ly/Lz with their derivatives along the attitude motion.

    L'' = jacobian (theta'', phi'') + rest, per row (v, r).
    """

    lv: float
    lr: float
    dlv: float
    dlr: float
    rest_v: float
    rest_r: float
    jacobian: tuple[float, float, float, float]  # (dLv/dtheta, dLv/dphi, dLr/dtheta, dLr/dphi)


def tilt_jet(phi_: float, theta: float, psi: float, p: float, q: float, r: float, psi_dd: float) -> TiltJet:
    """L_v, L_r and their derivatives; psi'' is given (the one the psi law asks for).

    With A = tan(theta), B = tan(phi)/cos(theta): (L_v, L_r) = Rot(psi) (A, -B).
    """
    tp, tt, sec_t = math.tan(phi_), math.tan(theta), 1.0 / math.cos(theta)
    sec2_t, sec2_p = sec_t * sec_t, 1.0 + tp * tp
    c, s = math.cos(psi), math.sin(psi)
    a, da, rest_a = tt, sec2_t * q, 2.0 * sec2_t * tt * q * q
    b = tp * sec_t
    b_p, b_t = sec2_p * sec_t, tp * sec_t * tt
    b_pp, b_pt, b_tt = 2.0 * sec2_p * tp * sec_t, sec2_p * sec_t * tt, tp * sec_t * (tt * tt + sec2_t)
    db = b_p * p + b_t * q
    rest_b = b_pp * p * p + 2.0 * b_pt * p * q + b_tt * q * q
    lv, lr = a * c + b * s, a * s - b * c
    return TiltJet(
        lv,
        lr,
        da * c + db * s - r * lr,
        da * s - db * c + r * lv,
        rest_a * c + rest_b * s - 2.0 * r * (da * s - db * c) - psi_dd * lr - r * r * lv,
        rest_a * s - rest_b * c + 2.0 * r * (da * c + db * s) + psi_dd * lv - r * r * lr,
        (sec2_t * c + b_t * s, b_p * s, sec2_t * s - b_t * c, -b_p * c),
    )


@dataclass(frozen=True)
class AxisGains:
    """Gains of one under-actuated chain: manifold (62), attractor (65), reaching law (66)."""

    manifold: FixedTimeGains
    attractor: FixedTimeGains
    reaching: ReachingGains


class AxisTerms(NamedTuple):
    """One under-actuated chain at one sample."""

    xi: float  # position error [m]
    varpi: float  # manifold (62) [m/s]
    accel: float  # demanded acceleration a = ref'' - varpi, before the clamp [m/s^2]
    ups1: float  # Upsilon_1 (64) [m/s^2]
    dups1: float  # Upsilon_1' on the model [m/s^3]
    ups2: float  # Upsilon_2 (65) [m/s^3]
    rhs: float  # G (row of J) . (theta'', phi'') that (66) asks for [m/s^4]
    residual_gain: float  # Upsilon_2' - reaching = residual_gain * delta on the nominal model [1/s]


def axis_terms(ref: Jet, pos: float, vel: float, lv: float, dlv: float, rest: float,
               G: tuple[float, float, float], gains: AxisGains, a_max: float) -> AxisTerms:
    """The chain (62)-(66) of one axis, on the model xi'' = G L - ref'' with G = g + z*''.

    Args:
        ref: the axis reference and its derivatives.
        pos: position [m]; ``vel`` its rate [m/s].
        lv: the axis' virtual input (L_v or L_r); ``dlv`` its rate; ``rest`` its second
            derivative without the angular accelerations (:class:`TiltJet`).
        G: g + z*'' and its first two derivatives.
        gains: the chain's gains.
        a_max: clamp of the demanded acceleration [m/s^2].
    """
    r0, r1, r2, r3, r4 = ref
    g0, g1, g2 = G
    xi, dxi = pos - r0, vel - r1
    p1 = phi(xi, gains.manifold)
    ddxi = g0 * lv - r2  # (63), the model's xi''
    dddxi = g1 * lv + g0 * dlv - r3
    varpi = dxi + p1.value  # (62)
    dvarpi = ddxi + p1.d1 * dxi
    ddvarpi = dddxi + p1.d2 * dxi * dxi + p1.d1 * ddxi
    a, da, dda = r2 - varpi, r3 - dvarpi, r4 - ddvarpi  # demanded acceleration, clamped below
    clamp = soft_clamp(a, a_max)
    ups1 = g0 * lv - clamp.value  # (64): g L_v - x*'' + varpi when the clamp is linear
    dups1 = g1 * lv + g0 * dlv - clamp.d1 * da
    p2 = phi(ups1, gains.attractor)
    ups2 = dups1 + p2.value  # (65)
    rhs = (reaching_law(ups2, gains.reaching) - p2.d1 * dups1 + clamp.d2 * da * da + clamp.d1 * dda
           - g2 * lv - 2.0 * g1 * dlv - g0 * rest)  # (66) solved for the angular accelerations' part
    return AxisTerms(xi, varpi, a, ups1, dups1, ups2, rhs, clamp.d1 * (p1.d1 + p2.d1) + clamp.d2 * da)


@dataclass(frozen=True)
class FixedTimeChannel:
    """A fully actuated channel (z or psi): manifold (58) and reaching law (59); pure."""

    manifold: FixedTimeGains
    reaching: ReachingGains

    def demand(self, e: float, de: float, dt: float) -> ChannelDemand:
        """Upsilon = e' + phi(e) (58) and the e'' that makes Upsilon' follow (59), as in (60), (61)."""
        p = phi(e, self.manifold)
        s = de + p.value
        return ChannelDemand(s, reaching_law(s, self.reaching) - p.d1 * de)


@dataclass(frozen=True)
class NestedHorizontal:
    """NSTSMC of x-theta and y-phi: two nested fixed-time attractors each (62)-(68); pure.

    Attributes:
        g: the model's gravity [m/s^2].
        x: gains of the x chain; ``y`` of the y chain.
        a_max: clamp of the demanded horizontal accelerations [m/s^2], > 0.
    """

    g: float
    x: AxisGains
    y: AxisGains
    a_max: float

    def __post_init__(self) -> None:
        require("a_max", self.a_max, self.a_max > 0.0, "> 0")

    def demand(self, state: State, ref: FlightSample, psi_dd: float, dt: float) -> HorizontalDemand:
        """(67) and (68) solved together for (theta'', phi'') (module doc)."""
        x, y, _, vx, vy, _, phi_, theta, psi, p, q, r = state
        tj = tilt_jet(phi_, theta, psi, p, q, r, psi_dd)
        G = (self.g + ref.z[2], ref.z[3], ref.z[4])
        tx = axis_terms(ref.x, x, vx, tj.lv, tj.dlv, tj.rest_v, G, self.x, self.a_max)
        ty = axis_terms(ref.y, y, vy, tj.lr, tj.dlr, tj.rest_r, G, self.y, self.a_max)
        j00, j01, j10, j11 = tj.jacobian
        scale = 1.0 / (G[0] * (j00 * j11 - j01 * j10))  # det = -sec^2(phi) sec^3(theta)
        return HorizontalDemand(
            (j11 * tx.rhs - j01 * ty.rhs) * scale,
            (j00 * ty.rhs - j10 * tx.rhs) * scale,
            G[0] * (j00 * tx.ups2 + j10 * ty.ups2),
            G[0] * (j01 * tx.ups2 + j11 * ty.ups2),
            (tx, ty),
        )
