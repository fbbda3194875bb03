"""A parameter's range is declared once and refused everywhere: the law, the FMU, the orchestrator's plan.

- ``Interval.bounds`` turns open bounds into the next double (integer) inside, which admits
  exactly the values the open interval does: the model description's min/max lose nothing.
- The orchestrator reads them back (``orchestrator.system.ranges``) and shows open bounds open.
- ``run --set`` and a sweep with a value outside its range exit 2 before the first run, with
  one line naming the parameter as the user wrote it, the value and the range, and write nothing:
  the cart-pendulum's plant and controllers and the Sensor (the designed FMUs:
  tests/test_design_command.py).
- Each value is checked once on any path (issue 27): a law's gain and settings objects built in
  Python check their fields, an FMU's values are checked by ``resolve`` and the objects built
  from them are not checked again; both refuse a bad value in the same words.
"""

import collections
import math

import pytest

from controllers import FixedTimeGains, GainError, RBFSettings, ReachingGains, fixed_time, interval, parameters, rbf
from controllers.cart_pendulum import law as cart_law
from controllers.cart_pendulum.params import cart_pendulum_law
from controllers.cart_pendulum.params import parameters as cart_parameters
from controllers.parameters import AT_LEAST_ONE, G_LOW, NON_NEGATIVE, POSITIVE, Interval, check_value
from controllers.quadcopter.params import parameters as quadcopter_parameters
from controllers.quadcopter import fosmc as quadcopter_fosmc
from controllers.quadcopter import model as quadcopter_model
from controllers.quadcopter.params import quadcopter_law
from orchestrator import cli
from orchestrator.system.ranges import range_text

INTERVALS = [POSITIVE, NON_NEGATIVE, AT_LEAST_ONE, G_LOW, Interval(0.0, 1.0), Interval(1.0, 2.0), Interval(-3.5, 0.25),
             Interval(high=-1.0), Interval(high=2.0, high_open=False)]


def probes(interval):
    for bound in (interval.low, interval.high):
        if math.isfinite(bound):
            yield from (bound, math.nextafter(bound, -math.inf), math.nextafter(bound, math.inf), bound - 0.5,
                        bound + 0.5)


@pytest.mark.parametrize("interval", INTERVALS, ids=str)
def test_min_and_max_admit_exactly_the_declared_values(interval):
    low, high = interval.bounds()
    for value in probes(interval):
        inside = (low is None or value >= low) and (high is None or value <= high)
        assert inside == (value in interval), (interval, value)


@pytest.mark.parametrize("interval", INTERVALS, ids=str)
def test_integer_bounds_admit_exactly_the_declared_integers(interval):
    low, high = interval.bounds(integer=True)
    for value in range(-6, 7):
        inside = (low is None or value >= low) and (high is None or value <= high)
        assert inside == (value in interval), (interval, value)


@pytest.mark.parametrize("interval, shown", [(POSITIVE, "(0.0, inf)"), (NON_NEGATIVE, "[0.0, inf)"),
                                             (G_LOW, "(0.0, 1.0]"), (Interval(1.0, 2.0), "(1.0, 2.0)"),
                                             (Interval(0.5, 10.0, False, False), "[0.5, 10.0]"),
                                             (Interval(high=-1.0), "(-inf, -1.0)")], ids=str)
def test_the_orchestrator_shows_an_open_bound_open(interval, shown):
    assert range_text(*interval.bounds()) == shown


def test_a_value_outside_its_declaration_is_named_as_the_user_sets_it():
    with pytest.raises(GainError, match=r"^eta1 must be in \(0, 1\), received 1\.0$"):
        check_value("eta1", 1.0, Interval(0.0, 1.0))
    with pytest.raises(GainError, match=r"^F_max must be >= 0, received -1\.0$"):
        cart_pendulum_law("nstsmc", F_max=-1.0)
    with pytest.raises(GainError, match=r"^r_F must be > 0, received 0\.0$"):
        cart_pendulum_law("lqr", r_F=0.0)
    with pytest.raises(GainError, match=r"^ref_shape must be in \[0, 3\], received 4$"):
        cart_pendulum_law("smc", ref_shape=4)
    with pytest.raises(GainError, match=r"^ref_tau must be > 0, received 0\.0$"):
        cart_pendulum_law("smc", ref_shape=3, ref_tau=0.0)


@pytest.fixture
def checks(monkeypatch):
    """The names the one check sees, counted: the check as each module that calls it holds it."""
    seen = collections.Counter()

    def counting(name, value, valid, error=None):
        seen[name] += 1
        interval.check_value(name, value, valid, error)

    for module in (parameters, fixed_time, rbf, cart_law, quadcopter_fosmc, quadcopter_model):
        monkeypatch.setattr(module, "check_value", counting)
    return seen


@pytest.mark.parametrize("law, table, kind", [(cart_pendulum_law, cart_parameters, "nstsmc"),
                                              (quadcopter_law, quadcopter_parameters, "nstsmc"),
                                              (quadcopter_law, quadcopter_parameters, "fosmc")],
                         ids=["cart-pendulum", "quadcopter", "quadcopter-fosmc"])
def test_an_fmus_values_are_checked_once_on_the_way_to_the_law(checks, law, table, kind):
    rows = table(kind)
    law(kind, **({"rbf_on": True} if "rbf_on" in rows else {}))  # resolve, then the objects built from its values
    declared = [name for name, par in rows.items() if not isinstance(par.default, bool)]
    assert checks == dict.fromkeys(declared, 1)


def test_gains_and_settings_built_in_python_check_each_field_once(checks):
    FixedTimeGains(1.0, 1.0, 1.2, 0.6, 0.05, 1.5, name="2")
    ReachingGains(1.0, 1.0, 1.2, 0.6, name="_z")
    RBFSettings(spans=(0.5, 2.0))
    fields = ([f"{g}2" for g in fixed_time.FIXED_TIME_RANGES] + [f"{g}_bar_z" for g in fixed_time.REACHING_RANGES]
              + ["rbf span 0", "rbf span 1"] + [f"rbf_{f}" for f in rbf.RBF_RANGES])
    assert checks == dict.fromkeys(fields, 1)


BUILT_IN_PYTHON = {  # a bad value of each object's fields, as a Python user builds the object
    "alpha1": lambda v: FixedTimeGains(v, 1.0, 1.2, 0.6, 0.05, 1.5, name="1"),
    "eps2": lambda v: FixedTimeGains(1.0, 1.0, 1.2, 0.6, 0.05, v, name="2"),
    "mu_bar": lambda v: ReachingGains(1.0, 1.0, v, 0.6),
    "rbf_nodes": lambda v: RBFSettings(spans=(0.5, 2.0), nodes=v),
    "rbf_g_low": lambda v: RBFSettings(spans=(0.5, 2.0), g_low=v),
    "rbf_sigma": lambda v: RBFSettings(spans=(0.5, 2.0), sigma=v),
}


@pytest.mark.parametrize("name, value, words", [
    ("alpha1", -1.0, r"> 0"), ("eps2", 2.0, r"in \(1, 2\)"), ("mu_bar", 1.0, r"> 1"),
    ("rbf_nodes", 17, r"in \[1, 16\]"), ("rbf_g_low", 0.0, r"in \(0, 1\]"), ("rbf_sigma", math.nan, r">= 0"),
])
def test_a_bad_gain_is_refused_alike_in_python_and_by_the_fmus_check(name, value, words):
    expected = rf"^{name} must be {words}, received {value!r}$"
    with pytest.raises(GainError, match=expected):
        BUILT_IN_PYTHON[name](value)
    with pytest.raises(GainError, match=expected):
        cart_pendulum_law("nstsmc", rbf_on=True, **{name: value})


def orchestrate(capsys, *argv):
    status = cli.main(list(argv))
    captured = capsys.readouterr()
    return status, captured.out, captured.err


@pytest.mark.parametrize("system, name, value, shown", [
    ("cart_pendulum_nstsmc", "controller.alpha1", "-1", r"\(0\.0, inf\)"),
    ("cart_pendulum_nstsmc", "controller.F_max", "-1", r"\[0\.0, inf\)"),
    ("cart_pendulum_nstsmc", "controller.ref_shape", "7", r"\[0, 3\]"),
    ("cart_pendulum_nstsmc", "plant.m", "-1", r"\(0\.0, inf\)"),
    ("cart_pendulum_lqr", "controller.r_F", "0", r"\(0\.0, inf\)"),
    ("cart_pendulum_smc", "controller.boundary", "0", r"\(0\.0, inf\)"),
    ("cart_pendulum_nstsmc_sensor", "sensor.sigma1", "-1", r"\[0\.0, inf\)"),
    ("cart_pendulum_nstsmc_sensor", "sensor.quantum2", "-0.1", r"\[0\.0, inf\)"),
    ("cart_pendulum_nstsmc_sensor", "sensor.tau3", "-1", r"\[0\.0, inf\)"),
    ("cart_pendulum_nstsmc_sensor", "sensor.delay_steps", "-1", r"\[0, inf\)"),
    ("cart_pendulum_nstsmc_sensor", "sensor.seed", "-1", r"\[0, inf\)"),
])
def test_run_set_outside_the_range_exits_2_before_the_first_step(capsys, tmp_path, system, name, value, shown):
    out = tmp_path / "out"
    status, stdout, stderr = orchestrate(capsys, "run", system, "--set", f"{name}={value}", "--out", str(out))
    assert status == 2
    lines = [line for line in stderr.splitlines() if line.startswith("orchestrate: error")]
    assert len(lines) == 1, stderr
    assert f"{name} (" in lines[0] and shown.replace("\\", "") in lines[0]
    assert f"received {float(value)!r}" in lines[0] or f"received {int(float(value))}" in lines[0]
    assert not out.exists()


@pytest.mark.parametrize("axis, values", [("plant.m", "[0.23, -1.0]"), ("controller.alpha1", "[0.3, -1.0]")])
def test_a_sweep_with_a_value_outside_its_range_is_refused_at_plan_time(capsys, tmp_path, axis, values):
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(f'name = "bad"\nsystem = "cart_pendulum_nstsmc"\n\n[sweep]\nmode = "grid"\n\n[sweep.axes]\n'
                     f'"{axis}" = {{ values = {values} }}\n', encoding="utf-8")
    out = tmp_path / "results"
    status, _, stderr = orchestrate(capsys, str(sweep), "--out", str(out))
    assert status == 2
    assert stderr.count("\n") == 1 and f"start value of {axis} (Real): expected a value in (0.0, inf)" in stderr
    assert "received -1.0" in stderr
    assert not out.exists()
