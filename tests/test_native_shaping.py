"""The native runtime's reference shaping (fmus/native/runtime/ns_shaping.c) against controllers/shaping.py.

Both solve the same bounded zero dynamics by the same Fourier collocation and chord iteration
(the same grids, refinement, stop criteria and kept modes), with different FFTs (numpy's
pocketfft, the runtime's radix 2), so they agree to round-off, not bit for bit. Round-off in
the series of -psi(z*) is amplified by omega^n in the n-th derivative; the tolerance is its
worst case: one ulp of the largest correction in every mode of the grid, all aligned. The C
side runs in a small host (tests/hosts/shaping_cart.c) on the hand-written cart-pendulum's
zero dynamics, the Python side on :meth:`CartPendulumModel.zero_dynamics`; a negative g turns
the upright rod into a hanging one, a centre.
"""

from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from controllers.cart_pendulum import CartPendulumModel
from controllers.errors import GainError
from controllers.reference import STEP_SMOOTHNESS, Reference, Shape
from controllers.shaping import MARGIN, regular_form, shape_reference

HOSTS = Path(__file__).parent / "hosts"
RUNTIME = Path(__file__).resolve().parents[1] / "fmus" / "native" / "runtime"
EPS = float(np.finfo(float).eps)
TILT_AGREEMENT = 1e-14  # max |z*| of the two, relative
L, G = 0.36, 9.81  # the cart's nominal rod half-length [m] and g [m/s^2]


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    cc = shutil.which("cc") or shutil.which("gcc")
    exe = tmp_path_factory.mktemp("shaping") / "shaping_cart"
    subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-fno-builtin-pow", f"-I{RUNTIME}", "-o",
                    str(exe), str(HOSTS / "shaping_cart.c"), str(RUNTIME / "ns_shaping.c"), str(RUNTIME / "ns_numeric.c"),
                    "-lm"], check=True, capture_output=True)
    return exe


def _dynamics(g: float):
    """The cart's zero dynamics (CartPendulumModel.zero_dynamics), for any sign of g."""
    if g > 0.0:
        return CartPendulumModel(l=L, g=g).zero_dynamics()
    k = 4.0 * L / 3.0
    return regular_form(psi=lambda theta: -k * np.arctanh(np.sin(theta)), dpsi=lambda theta: -k / np.cos(theta),
                        ddpsi=lambda theta: -k * np.sin(theta) / np.cos(theta) ** 2,
                        fbar1=lambda theta, omega, x, v: (g + k * omega**2 / np.cos(theta)) * np.tan(theta), phi0=g)


def _native(host: Path, ref: Reference, g: float, times) -> subprocess.CompletedProcess:
    args = [int(ref.shape), ref.offset, ref.amplitude, ref.period, ref.start]
    return subprocess.run([str(host), *map(repr, args), str(ref.smoothness), repr(L), repr(g),
                           *(repr(float(t)) for t in times)], capture_output=True, text=True)


CASES = {  # name -> (x*, g)
    "sine 0.3 m, 5 s": (Reference(0.0, Shape.SINE, 0.3, 5.0), G),
    "sine 0.3 m, 2 s from 1 s, offset": (Reference(0.1, Shape.SINE, 0.3, 2.0, 1.0), G),
    "smooth step 1 m, 3 s": (Reference(0.0, Shape.SMOOTH_STEP, 1.0, 3.0), G),
    "smooth step -0.5 m, 2 s from 1.5 s": (Reference(0.5, Shape.SMOOTH_STEP, -0.5, 2.0, 1.5), G),
    "hanging rod (a centre), sine 0.2 m, 3 s": (Reference(0.0, Shape.SINE, 0.2, 3.0), -G),
}


@pytest.mark.parametrize("name", CASES)
def test_the_native_shaped_jet_is_pythons_to_round_off(host, name):
    """y* and its four derivatives, C vs Python, over the window and beyond it, within the round-off bound."""
    ref, g = CASES[name]
    dynamics = _dynamics(g)
    shaped = shape_reference(ref, dynamics)
    times = np.linspace(ref.start - 8.0, ref.start + ref.period + 8.0, 1601)
    done = _native(host, ref, g, times)
    assert done.returncode == 0, done.stderr
    head, *rows = done.stdout.splitlines()
    points, _, tilt = head.split()
    assert int(points) == shaped.points  # the same grids, refined alike
    assert abs(float(tilt) - shaped.tilt) <= TILT_AGREEMENT * shaped.tilt
    native = np.array([[float(v) for v in row.split()] for row in rows])
    python = np.array([shaped.derivatives(float(t)) for t in times])
    base = np.array([ref.derivatives(float(t)) for t in times])
    length = ref.period if ref.shape is Shape.SINE else ref.period + 2.0 * MARGIN * math.sqrt(abs(dynamics.a2))
    omega = 2.0 * np.pi * np.arange(shaped.points // 2) / length
    correction = np.abs(python[:, 0] - base[:, 0]).max()  # max |psi(z*)|: the largest mode is below it
    assert correction > 1e-3  # a shaped reference, not x* itself
    bound = np.array([EPS * correction * np.sum(omega**n) for n in range(5)])
    error = np.abs(native - python).max(axis=0)
    assert np.all(error <= bound), (error, bound)


def test_the_native_step_is_the_c6_step():
    """The runtime's smooth step is the references' default (C6) one, which shaping needs."""
    assert STEP_SMOOTHNESS == 6


REFUSALS = {  # name -> (x*, g): shaping.py's GainError, in the C's words too
    "a lean too large to hold": (Reference(0.0, Shape.SINE, 3.0, 2.0), G),
    "a centre's step without a psi jet": (Reference(0.0, Shape.SMOOTH_STEP, 0.2, 3.0), -G),  # neither side gives one
    "a step too short for the largest grid": (Reference(0.0, Shape.SMOOTH_STEP, 1e-4, 0.02), G),
    "a sine at a centre's resonance": (Reference(0.0, Shape.SINE, 0.01, 2.0 * math.pi * math.sqrt(4.0 * L / 3.0 / G)),
                                       -G),
}


@pytest.mark.parametrize("name", REFUSALS)
def test_the_native_shaping_refuses_as_python_does(host, name):
    ref, g = REFUSALS[name]
    with pytest.raises(GainError, match="reference shaping") as err:
        shape_reference(ref, _dynamics(g))
    done = _native(host, ref, g, [])
    assert done.returncode == 1
    assert done.stderr.strip() == str(err.value)
