"""Fixed-time study of section 3.1: settling times of the scalar laws against the bounds (25), (28).

Both laws are scalar and autonomous, ``s' = -sign(s) f(|s|)`` with ``f > 0`` for ``s > 0``:

- the reaching law (17) with the exponents of (24): ``f(s) = -reaching_law(s, g)``;
- the manifold on the sliding phase, ``varpi = 0`` in (26): ``xi' = -phi(xi)``, ``f(s) = phi(s, g).value``.

``|s|`` decreases monotonically, so the time from ``s0`` to the band ``|s| <= band`` is exactly
``T(s0) = int_band^s0 ds / f(s)``, and its least upper bound over all initial values is the
same integral up to infinity. Two independent routes compute T: quadrature of that integral
(:func:`time_to_band`) and simulation (:func:`simulated_time_to_band`).

In the rho band of (9)-(10) the manifold's f is linear plus higher order, so xi -> 0 only
exponentially: its time to reach 0 is infinite and (25)/(28), which bound that time, cannot
hold. What is finite is the time to enter a band; the sweeps use |s| <= DEFAULT_BAND = 1e-3
(the settling band our comparison pages use), inside rho = 0.05, so the exponential region counts.

Offline analysis: this module imports scipy (and matplotlib inside :func:`plot_sweeps`), so
the FMUs, which have numpy only (docs/design.md), must not import it; ``controllers/__init__``
does not.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from itertools import pairwise
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq

from .errors import ControllerError, require
from .fixed_time import FixedTimeGains, ReachingGains, phi, reaching_law

__all__ = [
    "DEFAULT_BAND",
    "QUAD_RTOL",
    "SIM_RTOL",
    "ScalarLaw",
    "scalar_law",
    "two_power_law",
    "time_to_band",
    "simulated_time_to_band",
    "least_upper_bound",
    "two_power_closed_form",
    "printed_bound_25",
    "printed_bound_28",
    "corrected_bound",
    "critical_band",
    "SettlingSweep",
    "settling_sweep",
    "plot_sweeps",
]

DEFAULT_BAND = 1e-3  # the settling band our comparison pages use (|x|, |theta| < 1e-3), here on s itself
QUAD_RTOL = 1e-12  # relative tolerance asked of each quad piece
SIM_RTOL = 1e-10  # rtol of the simulation route; measured agreement with quadrature ~1e-10

# Past these, exp(u) leaves the normal float range; the integrand s/f(s) there is the
# limit 0 (finite-time law at 0, superlinear law at infinity).
_LOG_HUGE = math.log(sys.float_info.max)
_LOG_TINY = math.log(sys.float_info.min)


@dataclass(frozen=True)
class ScalarLaw:
    """The scalar law ``s' = -sign(s) f(|s|)``.

    Attributes:
        rate: f(s) for s >= 0, positive for s > 0.
        breakpoints: values of s where f changes formula (kinks); quadrature splits there.
        order_at_zero: p of the leading term f(s) ~ c s^p as s -> 0. p < 1: the integral of
            1/f converges at 0 (finite-time convergence); p >= 1: it diverges.
        order_at_infinity: q of f(s) ~ c s^q as s -> infinity. q > 1: the integral of 1/f
            converges at infinity (the fixed-time property); q <= 1: it diverges.
        name: label for plots.
    """

    rate: Callable[[float], float]
    breakpoints: tuple[float, ...] = ()
    order_at_zero: float = 1.0
    order_at_infinity: float = 1.0
    name: str = ""


def scalar_law(g: FixedTimeGains | ReachingGains) -> ScalarLaw:
    """The scalar law of a gain set: manifold (26) for FixedTimeGains, reaching law (24) for ReachingGains.

    The manifold's f is linear plus higher order near 0 (the rho band of (10):
    (alpha + beta chi_bar) s + beta varsigma s^eps + ...): convergence inside |s| < rho is
    exponential, so the time to reach 0 is infinite and only the time to enter a band > 0 is
    finite. The reaching law keeps beta s^eta near 0 and reaches 0 in finite time.
    """
    if isinstance(g, FixedTimeGains):
        return ScalarLaw(
            rate=lambda s: phi(s, g).value,
            breakpoints=(g.rho, 1.0),
            order_at_zero=1.0,
            order_at_infinity=g.mu,
            name="manifold (26): xi' = -phi(xi)",
        )
    return ScalarLaw(
        rate=lambda s: -reaching_law(s, g),
        breakpoints=(1.0,),
        order_at_zero=g.eta,
        order_at_infinity=g.mu,
        name="reaching law (17)/(24)",
    )


def two_power_law(a: float, b: float, p: float, q: float) -> ScalarLaw:
    """The pure two-power law ``s' = -a s^p - b s^q`` (s > 0), ``0 <= p < 1 < q``."""
    _check_two_power(a, b, p, q)
    # Not a kink, but where the two terms are equal: the integrand changes regime there.
    crossover = (a / b) ** (1.0 / (q - p))
    return ScalarLaw(
        rate=lambda s: a * s**p + b * s**q,
        breakpoints=(crossover,),
        order_at_zero=p,
        order_at_infinity=q,
        name=f"{a:g} s^{p:g} + {b:g} s^{q:g}",
    )


def _check_two_power(a: float, b: float, p: float, q: float) -> None:
    require("a", a, a > 0.0, "> 0")
    require("b", b, b > 0.0, "> 0")
    require("p", p, 0.0 <= p < 1.0, "in [0, 1)")
    require("q", q, q > 1.0, "> 1")


def _log_integrand(u: float, rate: Callable[[float], float]) -> float:
    """ds / f(s) = (s / f(s)) du with s = e^u."""
    if u < _LOG_TINY or u > _LOG_HUGE:
        return 0.0
    s = math.exp(u)
    try:
        return s / rate(s)
    except OverflowError:  # f(s) beyond the float range: s/f(s) < s/1.8e308, the tail's limit 0
        return 0.0


def time_to_band(law: ScalarLaw, s0: float, band: float) -> float:
    """Time from s0 to |s| <= band, by quadrature of ``int_band^s0 ds / f(s)``.

    The interval is split at the law's breakpoints inside (band, s0), and each piece is
    integrated in u = ln s, which makes the integrand smooth and O(1) over many decades:
    near 0 it is s^(1-p)/c, far out s^(1-q)/c. ``s0 = inf`` gives the least upper bound.
    Where s or f(s) leaves the float range (s^q > 1.8e308) the integrand is taken as 0; the
    neglected tail, ~exp(-709 (q-1)/q) relative, is below 1e-12 for q >= 1.05.

    Args:
        law: the scalar law.
        s0: initial value, >= 0 (inf allowed).
        band: target band, >= 0; 0 means the time to reach 0.

    Returns:
        The time [s]; 0 if s0 <= band, inf if the integral diverges (band = 0 for a law with
        order_at_zero >= 1, or s0 = inf for order_at_infinity <= 1).
    """
    require("s0", s0, s0 >= 0.0, ">= 0")
    require("band", band, 0.0 <= band < math.inf, "in [0, inf)")
    if s0 <= band:
        return 0.0
    if (band == 0.0 and law.order_at_zero >= 1.0) or (s0 == math.inf and law.order_at_infinity <= 1.0):
        return math.inf
    cuts = [band, *sorted(b for b in law.breakpoints if band < b < s0), s0]
    total = 0.0
    for lo, hi in pairwise(cuts):
        u_lo = math.log(lo) if lo > 0.0 else -math.inf
        u_hi = math.log(hi) if hi < math.inf else math.inf
        value, _ = quad(_log_integrand, u_lo, u_hi, args=(law.rate,), epsabs=0.0, epsrel=QUAD_RTOL, limit=200)
        total += value
    return total


def simulated_time_to_band(
    law: ScalarLaw, s0: float, band: float, *, rtol: float = SIM_RTOL, t_max: float = 1e4
) -> float:
    """Time from s0 to |s| <= band by simulation: solve_ivp (DOP853) with a terminal event at |s| = band.

    Args:
        law: the scalar law.
        s0: initial value, >= 0.
        band: target band, > 0 (the event needs a crossing).
        rtol: relative tolerance; atol = rtol * band, so the error stays relative down to the band.
        t_max: horizon [s]; not entering the band by then is an error.

    Raises:
        ControllerError: the band was not entered within t_max.
    """
    require("s0", s0, 0.0 <= s0 < math.inf, "in [0, inf)")
    require("band", band, 0.0 < band < math.inf, "in (0, inf)")
    if s0 <= band:
        return 0.0

    def rhs(_t: float, y: np.ndarray) -> list[float]:
        s = float(y[0])  # Python floats: numpy scalars would slow the per-call law evaluation
        return [-math.copysign(law.rate(abs(s)), s)]

    def entered(_t: float, y: np.ndarray) -> float:
        return abs(float(y[0])) - band

    entered.terminal = True  # type: ignore[attr-defined]
    entered.direction = -1.0  # type: ignore[attr-defined]
    sol = solve_ivp(rhs, (0.0, t_max), [s0], method="DOP853", rtol=rtol, atol=rtol * band, events=entered)
    if sol.status != 1:
        raise ControllerError(f"{law.name}: |s| did not enter {band:g} from s0 = {s0:g} within t_max = {t_max:g} s")
    return float(sol.t_events[0][0])


def least_upper_bound(law: ScalarLaw, band: float) -> float:
    """The least upper bound over all s0 of the time to enter |s| <= band: ``int_band^inf ds / f(s)``."""
    return time_to_band(law, math.inf, band)


def two_power_closed_form(a: float, b: float, p: float, q: float) -> float:
    """``int_0^inf dz / (a z^p + b z^q)`` for ``0 <= p < 1 < q``: the least upper bound of the settling time to 0.

    Write a z^p + b z^q = a z^p (1 + t) with t = (b/a) z^(q-p). Then
    dz = (1/(q-p)) (a/b)^(1/(q-p)) t^(1/(q-p) - 1) dt, and with m = (1-p)/(q-p) in (0, 1)

        I = (a/b)^m / (a (q-p)) int_0^inf t^(m-1) / (1+t) dt
          = (a/b)^m B(m, 1-m) / (a (q-p)) = Gamma(m) Gamma(1-m) / ((q-p) a^(1-m) b^m)
          = pi / ((q-p) sin(pi m) a^(1-m) b^m).
    """
    _check_two_power(a, b, p, q)
    m = (1.0 - p) / (q - p)
    return math.pi / ((q - p) * math.sin(math.pi * m) * a ** (1.0 - m) * b**m)


def printed_bound_25(g: FixedTimeGains | ReachingGains) -> float:
    """The bound (25) as printed: ``1/((alpha+beta)(mu-1)) + ln(1 + alpha/beta) / (beta (1-eta))``.

    The second term's denominator is a typo (docs/paper.md): it should be alpha (1-eta). Printed
    and correct agree when alpha = beta; for beta > alpha the printed value is too small.
    """
    return 1.0 / ((g.alpha + g.beta) * (g.mu - 1.0)) + math.log1p(g.alpha / g.beta) / (g.beta * (1.0 - g.eta))


def printed_bound_28(g: FixedTimeGains) -> float:
    """The bound (28) as printed: (25)'s formula in the accented quantities of (27).

    (28) is derived "from (27)", the law of Lambda = xi^2/2:
    Lambda' = -alpha` Lambda^((kappa+1)/2) - beta` Lambda^((gamma+1)/2), with alpha` = sqrt(2) alpha,
    beta` = sqrt(2) beta as printed after (27). mu` and eta` are never defined; taken here as
    the exponents of Lambda in (27), mu` = (mu+1)/2 and eta` = (eta+1)/2, which makes (27) the
    shape of (24) and (28) the formula (25) applied to it. The derivation is not sound:
    |xi|^(k+1) = (2 Lambda)^((k+1)/2), so the factor is 2^((k+1)/2), not sqrt(2); the switch is at
    |xi| = 1, i.e. Lambda = 1/2, not 1; and it bounds the time to xi = 0, infinite for the
    manifold (see :func:`scalar_law`). The right bound needs no Lyapunov detour:
    :func:`corrected_bound` on the manifold's own gains.
    """
    a, b = math.sqrt(2.0) * g.alpha, math.sqrt(2.0) * g.beta
    mu, eta = 0.5 * (g.mu + 1.0), 0.5 * (g.eta + 1.0)
    return 1.0 / ((a + b) * (mu - 1.0)) + math.log1p(a / b) / (b * (1.0 - eta))


def corrected_bound(g: FixedTimeGains | ReachingGains) -> float:
    """(25) recomputed: ``1/((alpha+beta)(mu-1)) + ln(1 + alpha/beta) / (alpha (1-eta))``.

    Both pieces of (24) integrate exactly: int_1^inf ds / ((alpha+beta) s^mu) = 1/((alpha+beta)(mu-1)),
    and with w = s^(1-eta), int_0^1 ds / (alpha s + beta s^eta) = int_0^1 dw / ((1-eta)(alpha w + beta))
    = ln(1 + alpha/beta) / (alpha (1-eta)). So for ReachingGains this is the least upper bound of
    the time to reach 0. For FixedTimeGains it is that of the manifold without its rho band
    (chi = |s|^eta sign(s) throughout): a valid bound on the time to enter |xi| <= rho, not
    on smaller bands, where the manifold converges only exponentially.
    """
    return 1.0 / ((g.alpha + g.beta) * (g.mu - 1.0)) + math.log1p(g.alpha / g.beta) / (g.alpha * (1.0 - g.eta))


def critical_band(law: ScalarLaw, bound: float) -> float:
    """The band b* with ``least_upper_bound(law, b*) == bound``.

    The least upper bound decreases with the band, so ``bound`` holds for every initial value
    exactly for bands >= b*; for smaller bands some initial values take longer.

    Returns:
        b*; 0.0 if the bound holds down to s = 0.
    """
    require("bound", bound, bound > 0.0, "> 0")
    require("order_at_infinity", law.order_at_infinity, law.order_at_infinity > 1.0, "> 1 (else no band has a finite bound)")
    # Equal within quadrature error counts as holding: corrected_bound is exact at 0 for (24).
    if least_upper_bound(law, 0.0) <= bound * (1.0 + 100.0 * QUAD_RTOL):
        return 0.0

    def excess(u: float) -> float:
        return least_upper_bound(law, math.exp(u)) - bound

    lo, hi = -1.0, 1.0
    while excess(lo) <= 0.0:  # the excess grows without bound as the band shrinks (diverging or > bound at 0)
        lo *= 2.0
    while excess(hi) >= 0.0:
        hi *= 2.0
    return math.exp(brentq(excess, lo, hi, xtol=1e-12, rtol=1e-12))


@dataclass(frozen=True)
class SettlingSweep:
    """Settling times over initial values, with the bounds to draw them against.

    Attributes:
        name: the law's label.
        band: the band [-] the times are measured to.
        s0: initial values [-], increasing.
        t_quad: time to enter the band by quadrature [s].
        t_sim: the same by simulation [s]; None if not simulated.
        bounds: label -> bound [s]: the printed one(s), the corrected (25), and the least
            upper bound to this band.
    """

    name: str
    band: float
    s0: np.ndarray
    t_quad: np.ndarray
    t_sim: np.ndarray | None
    bounds: dict[str, float]


def settling_sweep(
    g: FixedTimeGains | ReachingGains,
    band: float = DEFAULT_BAND,
    s0: Sequence[float] | np.ndarray | None = None,
    *,
    simulate: bool = True,
) -> SettlingSweep:
    """Settling time to |s| <= band against the initial value, for the law of ``g`` (see :func:`scalar_law`).

    Args:
        g: manifold gains (bounds (25) and (28) as printed) or reaching-law gains (bound (25)).
        band: target band, > 0.
        s0: initial values; default 33 log-spaced over 1e-2 .. 1e6 (eight decades).
        simulate: also run the simulation route (about 10 ms per point).
    """
    law = scalar_law(g)
    s0_arr = np.logspace(-2.0, 6.0, 33) if s0 is None else np.sort(np.asarray(s0, dtype=float))
    t_quad = np.array([time_to_band(law, float(s), band) for s in s0_arr])
    t_sim = np.array([simulated_time_to_band(law, float(s), band) for s in s0_arr]) if simulate else None
    bounds = {"(25) as printed": printed_bound_25(g)}
    if isinstance(g, FixedTimeGains):
        bounds["(28) as printed"] = printed_bound_28(g)
    bounds["(25) corrected"] = corrected_bound(g)
    bounds[f"least upper bound, band {band:g}"] = least_upper_bound(law, band)
    return SettlingSweep(law.name, band, s0_arr, t_quad, t_sim, bounds)


# Wider dotted line for the corrected bound: it coincides with the printed one when alpha = beta.
_BOUND_STYLES = {
    "(25) as printed": ("--", "tab:gray", 1.5),
    "(28) as printed": ("-.", "tab:gray", 1.5),
    "(25) corrected": (":", "tab:green", 2.5),
}


def plot_sweeps(sweeps: Sequence[SettlingSweep], path: str | Path) -> Path:
    """Draw each sweep's settling times against its bounds (log x axis), one panel per sweep, into a PNG.

    Returns:
        The path written.
    """
    # Imported here so that the numeric functions work where matplotlib is not installed.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.0 * len(sweeps), 4.5), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(sweeps), squeeze=False)[0]
    for ax, sw in zip(axes, sweeps):
        ax.semilogx(sw.s0, sw.t_quad, "-", color="k", label="quadrature")
        if sw.t_sim is not None:
            ax.semilogx(sw.s0, sw.t_sim, "o", mfc="none", color="tab:blue", label="simulation")
        for label, value in sw.bounds.items():
            style, color, width = _BOUND_STYLES.get(label, ("-", "tab:red", 1.5))
            ax.axhline(value, linestyle=style, color=color, linewidth=width, label=f"{label}: {value:.4g} s")
        ax.set_xlabel("initial value s0 [-]")
        ax.set_ylabel(f"time to |s| <= {sw.band:g} [s]")
        ax.set_title(sw.name)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize="small", loc="lower right")
    out = Path(path)
    fig.savefig(out, dpi=120)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m controllers.settling OUT.png``: the fixed-time study of the cart-pendulum's default gains.

    Draws the manifold (47) and the reaching law (51) of the default NSTSMC
    (controllers/cart_pendulum/params.py) against their bounds, and prints the bounds and the
    worst simulated time as a Markdown table.
    """
    import argparse

    from .cart_pendulum.params import parameters

    parser = argparse.ArgumentParser(prog="python -m controllers.settling", description=main.__doc__.split("\n")[0])
    parser.add_argument("out", type=Path, help="PNG to write")
    parser.add_argument("--band", type=float, default=DEFAULT_BAND, help="band |s| <= band (default %(default)g)")
    args = parser.parse_args(argv)
    p = {name: par.default for name, par in parameters("nstsmc").items()}
    manifold = FixedTimeGains(*(p[f"{g}1"] for g in ("alpha", "beta", "mu", "eta", "rho", "eps")), name="1")
    reaching = ReachingGains(p["alpha_bar"], p["beta_bar"], p["mu_bar"], p["eta_bar"])
    sweeps = [settling_sweep(manifold, args.band), settling_sweep(reaching, args.band)]
    plot_sweeps(sweeps, args.out)
    print("| law | " + " | ".join(sweeps[0].bounds) + " | worst simulated, s0 = 1e6 |")
    print("|---" * (len(sweeps[0].bounds) + 2) + "|")
    for sw in sweeps:
        cells = [f"{sw.bounds[label]:.4g}" if label in sw.bounds else "-" for label in sweeps[0].bounds]  # as the doc
        print(f"| {sw.name} | " + " | ".join(cells) + f" | {sw.t_sim[-1]:.4g} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
