"""Reference shapes: their derivatives are exact."""

import pytest

from controllers import GainError, Reference, Shape

FD_STEP = 1e-5
FD_TOL = 1e-5


@pytest.mark.parametrize(
    "ref",
    [
        Reference(offset=1.0, shape=Shape.SINE, amplitude=0.5, period=4.0, start=1.0),
        Reference(offset=-1.0, shape=Shape.SMOOTH_STEP, amplitude=2.0, period=3.0, start=0.5),
    ],
)
@pytest.mark.parametrize("t", [1.3, 2.0, 3.1])
def test_derivatives_match_finite_differences(ref, t):
    d = ref.derivatives(t)
    lo, hi = ref.derivatives(t - FD_STEP), ref.derivatives(t + FD_STEP)
    for order in range(4):
        fd = (hi[order] - lo[order]) / (2 * FD_STEP)
        assert d[order + 1] == pytest.approx(fd, rel=FD_TOL, abs=FD_TOL * max(1.0, abs(d[order + 1])))


def test_smooth_step_ends_flat_at_its_height():
    ref = Reference(offset=1.0, shape=Shape.SMOOTH_STEP, amplitude=2.0, period=3.0, start=0.5)
    assert ref.derivatives(0.0) == (1.0, 0.0, 0.0, 0.0, 0.0)
    assert ref.derivatives(3.5) == (3.0, 0.0, 0.0, 0.0, 0.0)
    end = ref.derivatives(3.5 - 1e-9)
    assert end[0] == pytest.approx(3.0) and max(map(abs, end[1:])) < 1e-6
    assert ref.derivatives(2.0)[0] == pytest.approx(2.0)  # half-way by symmetry


def test_bad_shape_and_period_are_refused():
    with pytest.raises(GainError, match=r"shape must be one of \[0, 1, 2\], received 7"):
        Reference(shape=7)
    with pytest.raises(GainError, match="period must be > 0"):
        Reference(shape=Shape.SINE, period=0.0)
