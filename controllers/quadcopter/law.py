"""Flight control of the quadcopter (paper section 4.2, eqs (53)-(68)): what the NSTSMC and the FOSMC share.

A flight law (:class:`FlightLaw`) is a z channel, a psi channel and a horizontal part
(x-theta, y-phi), allocated to rotor speeds through the model (53), whose equations, virtual
inputs L_v, L_r and rotor convention are in :mod:`.model`. The NSTSMC's parts are in
:mod:`.nstsmc`, the FOSMC baseline's in :mod:`.fosmc`; this module holds the interfaces they
fill and the clamp both use.

Omega_bar enters U2, U3 and depends on the rotor speeds they produce: solved by fixed-point
passes from the last applied value (contraction ~ Jr |p| / (b l w) << 1) until the speeds used
and the speeds produced agree to OMEGA_RTOL.

Envelope: the laws divide by Lz = cos(phi) cos(theta) and by the determinant of the x-theta,
y-phi system (:mod:`.nstsmc`), so they are non-singular for |phi|, |theta| < pi/2;
:data:`ENVELOPE` (80 deg) is where the controller refuses to go on. The virtual inputs are
clamped (:func:`soft_clamp`): the demanded horizontal acceleration a = x*'' - varpi of each
axis passes through a C2 saturation S with |S| < a_max (identity for |a| <= a_max/2), so the
commanded tilt obeys tan(tilt) <= sqrt(2) a_max / (g + z*'').

RBF (Remark 7): Remark 7 replaces L_v, L_r by network estimates, but these are known
functions of the measured attitude; what is uncertain (mass, inertias, Delta) sits in the
drift and input gain of the four actuated equations, so, as in (29)-(39), one
:class:`~controllers.rbf.RBFEstimator` per actuated equation (z, phi, theta, psi) corrects
its nominal drift f and its relative input gain g (1 = nominal), on the channel's rate.
Each adapts with the sliding variable whose derivative that acceleration enters
(Upsilon_z, Upsilon_psi; for theta and phi the gradient G J^T (Upsilon_2x, Upsilon_2y)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Protocol

from ..errors import ControllerError
from ..fixed_time import PhiValue
from ..rbf import RBFEstimator, RBFSettings
from .model import QuadcopterModel, RotorLimits, State, mixing
from .reference import FlightReference, FlightSample

__all__ = ["ENVELOPE", "soft_clamp", "ChannelDemand", "Channel", "HorizontalDemand", "Horizontal", "FlightEstimators",
           "FlightOutput", "FlightLaw"]

ENVELOPE = math.radians(80.0)  # |phi|, |theta| beyond this: the laws are not used (module doc)
OMEGA_PASSES = 20  # most fixed-point passes for Omega_bar; near hover two reach OMEGA_RTOL
OMEGA_RTOL = 1e-13  # Omega_bar converged: the rotor speeds used agree with the ones they give


def soft_clamp(a: float, a_max: float) -> PhiValue:
    """C2 saturation S(a) with S' and S'': identity on |a| <= a_max/2, |S| < a_max beyond."""
    knee = 0.5 * a_max
    if abs(a) <= knee:
        return PhiValue(a, 1.0, 0.0)
    sg = 1.0 if a > 0.0 else -1.0
    th = math.tanh((abs(a) - knee) / knee)
    # tanh'(0) = 1, tanh''(0) = 0: value, slope and curvature meet the identity at the knee.
    return PhiValue(sg * knee * (1.0 + th), 1.0 - th * th, -2.0 * sg * th * (1.0 - th * th) / knee)


class ChannelDemand(NamedTuple):
    """A channel's outermost sliding variable and the error acceleration e'' it asks for."""

    sliding: float
    accel: float


class Channel(Protocol):
    """A fully actuated channel law."""

    def demand(self, e: float, de: float, dt: float) -> ChannelDemand: ...


class HorizontalDemand(NamedTuple):
    """The angular accelerations the x-theta and y-phi chains ask for."""

    theta_dd: float
    phi_dd: float
    adapt_theta: float  # sliding signal times gain that the theta estimator adapts with (39)
    adapt_phi: float
    terms: tuple  # the law's own diagnostics (AxisTerms pair or CascadeTerms)


class Horizontal(Protocol):
    """The under-actuated part of a flight law."""

    def demand(self, state: State, ref: FlightSample, psi_dd: float, dt: float) -> HorizontalDemand: ...


@dataclass(frozen=True)
class FlightEstimators:
    """RBF settings of the four actuated equations (inputs: vz, p, q, r respectively)."""

    z: RBFSettings
    phi: RBFSettings
    theta: RBFSettings
    psi: RBFSettings


class FlightOutput(NamedTuple):
    """One sample of a flight law."""

    w: tuple[float, float, float, float]  # rotor speeds held over the step [rad/s]
    U: tuple[float, float, float, float]  # inputs those speeds produce (after limits) [rad^2/s^2]
    n_limited: int  # rotors held at w_min or w_max in this step
    ref: FlightSample  # the reference at the sample t, the one the law used
    ref_next: FlightSample  # the reference at t + dt, the end of the interval the output is held over
    s_z: float  # Upsilon_z (58) or s_z of the FOSMC [m/s]
    s_psi: float  # Upsilon_psi (58) or s_psi [rad/s]
    horizontal: tuple  # the horizontal law's diagnostics
    f_hat: tuple[float, float, float, float]  # drift estimates of z'', phi'', theta'', psi''
    g_hat: tuple[float, float, float, float]  # input gains over their nominal values [-]


class FlightLaw:
    """A flight law: z and psi channels, a horizontal part, allocation to rotor speeds.

    The channels give the accelerations (z'', psi'', theta'', phi''); each is turned into its
    input by the nominal (53), corrected by the estimators when given, U2 and U3 with the
    Omega_bar fixed point; rotor speeds follow from :func:`inverse_mixing` within the limits.
    """

    def __init__(self, model: QuadcopterModel, reference: FlightReference, vertical: Channel, yaw: Channel,
                 horizontal: Horizontal, rotors: RotorLimits, estimators: FlightEstimators | None = None) -> None:
        self.model = model
        self.reference = reference
        self.vertical = vertical
        self.yaw = yaw
        self.horizontal = horizontal
        self.rotors = rotors
        self.estimators = (None if estimators is None else
                           tuple(RBFEstimator(s) for s in (estimators.z, estimators.phi, estimators.theta,
                                                           estimators.psi)))
        self._omega_bar = 0.0
        # The reference at the end of the last step, t + dt, is the next sample's when the host's
        # next t is that same float: computed once for the output and the next step's law.
        self._next: tuple[float, FlightSample] = (math.nan, reference.sample(0.0))

    def _sample(self, t: float) -> FlightSample:
        at, sample = self._next
        return sample if at == t else self.reference.sample(t)

    def demands(self, t: float, state: State, dt: float) -> tuple[FlightSample, ChannelDemand, ChannelDemand,
                                                                 HorizontalDemand]:
        """The reference and the channels' demands (z'' and psi'' include the reference's part).

        Side-effect free for the NSTSMC parts; the FOSMC's advance their memories.

        Raises:
            ControllerError: |phi| or |theta| beyond :data:`ENVELOPE`.
        """
        _, _, z, _, _, vz, phi_, theta, psi, _, _, r = state
        if not (abs(phi_) < ENVELOPE and abs(theta) < ENVELOPE):
            raise ControllerError(f"attitude outside the flight envelope |phi|, |theta| < {ENVELOPE:.4g} rad at "
                                  f"t = {t!r} s: phi = {phi_!r}, theta = {theta!r}")
        ref = self._sample(t)
        dz = self.vertical.demand(z - ref.z[0], vz - ref.z[1], dt)
        dpsi = self.yaw.demand(psi - ref.psi[0], r - ref.psi[1], dt)
        dz, dpsi = dz._replace(accel=dz.accel + ref.z[2]), dpsi._replace(accel=dpsi.accel + ref.psi[2])
        return ref, dz, dpsi, self.horizontal.demand(state, ref, dpsi.accel, dt)

    def step(self, t: float, state: State, dt: float) -> FlightOutput:
        """Sample the state at t, return the rotor speeds held over [t, t + dt], adapt the estimators."""
        _, _, _, _, _, vz, phi_, theta, _, p, q, r = state
        ref, dz, dpsi, hor = self.demands(t, state, dt)
        m = self.model
        jx1, jx2, jx3, jy1, jy2, jy3, jz2, jz3 = m.J
        gains = (m.bm * math.cos(phi_) * math.cos(theta), jx3, jy3, jz3)
        if self.estimators is None:
            features = None
            corrections = ((0.0, 1.0),) * 4
        else:
            features = [est.features((v,)) for est, v in zip(self.estimators, (vz, p, q, r))]
            corrections = [est.estimate(h, 0.0, 1.0) for est, h in zip(self.estimators, features)]
        (cz, gz), (cp, gp), (ct, gt), (cy, gy) = corrections
        f_z, f_psi = -m.g + cz, jz2 * p * q + cy
        U1 = (dz.accel - f_z) / (gz * gains[0])
        U4 = (dpsi.accel - f_psi) / (gy * gains[3])
        omega = self._omega_bar
        for _ in range(OMEGA_PASSES):
            f_phi = jx1 * q * omega + jx2 * q * r + cp
            f_theta = jy1 * p * omega + jy2 * p * r + ct
            U2 = (hor.phi_dd - f_phi) / (gp * gains[1])
            U3 = (hor.theta_dd - f_theta) / (gt * gains[2])
            w, n_limited = self.rotors.speeds((U1, U2, U3, U4))
            new = w[0] - w[1] + w[2] - w[3]
            converged = abs(new - omega) <= OMEGA_RTOL * (1.0 + abs(new))
            omega = new
            if converged:
                break
        self._omega_bar = omega
        applied = mixing(w)
        if features is not None and n_limited == 0:
            # As on the cart (controllers.cart_pendulum): no adaptation while a rotor limit, not a
            # model error, keeps the sliding variables off their reaching laws (no windup).
            signals = (dz.sliding, hor.adapt_phi, hor.adapt_theta, dpsi.sliding)
            for est, h, s, gain, u in zip(self.estimators, features, signals, gains, applied):
                est.update(h, s, 1.0, gain * u, dt)  # (39), the input in nominal-acceleration units
        self._next = (t + dt, self.reference.sample(t + dt))
        return FlightOutput(w, applied, n_limited, ref, self._next[1], dz.sliding, dpsi.sliding,
                            hor.terms, (f_z, f_phi, f_theta, f_psi), (gz, gp, gt, gy))
