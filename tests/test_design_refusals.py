"""Bad plant descriptions are refused with one message naming the thing and the fix."""

from pathlib import Path

import pytest

from controllers.design import ClassError, DescriptionError, DimensionError, ExpressionError, derive, loads

EXAMPLE = (Path(__file__).resolve().parents[1] / "controllers" / "design" / "examples" / "cart_pendulum.toml").read_text()
KINETIC = 'kinetic = "1/2*(M + m)*v^2 + m*l*cos(theta)*v*omega + 2/3*m*l^2*omega^2"'
POTENTIAL = 'potential = "m*g*l*cos(theta)"'

X_BLOCK = '''[[coordinates]]
name = "x"
unit = "m"
rate = "v"
description = "cart position"
range = [-10.0, 10.0]
'''
THETA_BLOCK = '''[[coordinates]]               # q_n: the transformation y = x - psi(theta) depends on it
name = "theta"
unit = "rad"
rate = "omega"
description = "rod angle from the upright, positive towards +x"
range = [-1.2, 1.2]           # |theta| < pi/2: where Gbar_2 = -cos(theta)/(l rho) is not zero
'''
DIRECT = '''[dynamics]
form = "direct"
F = { x = "0", theta = "g/l*sin(theta)" }
G = { x = "GX", theta = "GT" }
'''
ONE_COORDINATE = '''name = "Mass"
[[coordinates]]
name = "x"
unit = "m"
[input]
name = "F"
unit = "N"
kind = "force"
acts_on = "x"
[parameters.M]
unit = "kg"
default = 1.0
[dynamics]
form = "direct"
F = { x = "0" }
G = { x = "1/M" }
'''


def edit(old, new, text=EXAMPLE):
    assert old in text, old
    return text.replace(old, new, 1)


def direct(gx, gt):
    start = EXAMPLE.index("[dynamics]")
    end = EXAMPLE.index("[equilibrium]")
    return EXAMPLE[:start] + DIRECT.replace("GX", gx).replace("GT", gt) + "\n" + EXAMPLE[end:]


CASES = {
    # file format and types
    "unknown top-level key": (edit('name = "CartPendulum"', 'name = "CartPendulum"\ndynamic = 1'), DescriptionError,
                              r"unknown key 'dynamic' \(did you mean 'dynamics'.*; valid keys: name, coordinates"),
    "unknown coordinate key": (edit('unit = "m"\nrate = "v"', 'units = "m"\nrate = "v"'), DescriptionError,
                               r"coordinates\[0\]: unknown key 'units' \(did you mean 'unit'\?\)"),
    "parameter without unit": (edit('[parameters.M]\nunit = "kg"\n', '[parameters.M]\n'), DescriptionError,
                               r"parameters\.M: parameter 'M' has no unit; add unit = "),
    "unknown unit": (edit('unit = "N s/m"', 'unit = "N sec/m"'), DescriptionError,
                     r"parameters\.friction_cart\.unit: unknown unit 'sec' in 'N sec/m' \(did you mean 's'"),
    "run too short for the check": (edit('name = "CartPendulum"', 'name = "CartPendulum"\nstop_time = 0.5'),
                                    DescriptionError, r"stop_time: expected a run length > 1 s, received 0\.5"),
    "default of the wrong type": (edit("default = 2.5", 'default = "2.5"'), DescriptionError,
                                  r"parameters\.M\.default: expected a number, received str '2\.5'"),
    "default outside its range": (edit("default = 0.23", "default = -0.23"), DescriptionError,
                                  r"parameters\.m\.default: expected a value in \(0, inf\), received -0\.23"),
    "torque on a length": (edit('unit = "N"\nkind = "force"', 'unit = "N m"\nkind = "torque"'), DescriptionError,
                           r"input: a torque acting on 'x' \[m\] does no work of dimension J"),
    "unknown coordinate for the input": (edit('acts_on = "x"', 'acts_on = "cart"'), DescriptionError,
                                         r"input\.acts_on: unknown coordinate 'cart'"),
    # expressions
    "unknown symbol": (edit(POTENTIAL, 'potential = "m*g*l*cos(thta)"'), ExpressionError,
                       r"dynamics\.potential, column 11 of 'm\*g\*l\*cos\(thta\)': unknown symbol 'thta' "
                       r"\(did you mean 'theta'\?\)"),
    "unknown function": (edit(POTENTIAL, 'potential = "m*g*l*cosh(theta)"'), ExpressionError,
                         r"unknown function 'cosh' \(did you mean 'cos'"),
    "python power": (edit(POTENTIAL, 'potential = "m*g*l*cos(theta)**2"'), ExpressionError,
                     r"'\*\*' is not accepted; write powers with '\^'"),
    "a rate in the potential": (edit(POTENTIAL, 'potential = "m*g*l*cos(theta) + m*v^2"'), ExpressionError,
                                r"unknown symbol 'v'"),
    "syntax": (edit(POTENTIAL, 'potential = "m*g*l*cos(theta"'), ExpressionError, r"expected '\)'"),
    # dimensions
    "energy of the wrong dimension": (edit(POTENTIAL, 'potential = "m*g*cos(theta)"'), DimensionError,
                                      r"dynamics\.potential: expected dimension kg m\^2 s\^-2, received kg m s\^-2"),
    "sum of different dimensions": (edit(KINETIC, KINETIC[:-1] + ' + m*v"'), DimensionError,
                                    r"'\+' joins terms of different dimensions, kg m\^2 s\^-2 and kg m s\^-1"),
    "dimensional function argument": (edit(POTENTIAL, 'potential = "m*g*l*cos(l)"'), DimensionError,
                                      r"the argument of cos must be dimensionless, this one is m"),
    "friction of the wrong dimension": (edit('x = "friction_cart"', 'x = "friction_pivot"'), DimensionError,
                                        r"dynamics\.friction\.x: expected dimension kg s\^-1, received kg m\^2 s\^-1"),
    "unknown RBF key": (EXAMPLE.replace("[gains.rbf]\n", "[gains.rbf]\nspan = [0.5, 2.0]\n"), DescriptionError,
                        r"gains\.rbf: unknown key 'span' \(did you mean 'spans'"),
    "RBF nodes not an integer": (EXAMPLE.replace("[gains.rbf]\n", "[gains.rbf]\nnodes = 2.5\n"), DescriptionError,
                                 r"gains\.rbf\.nodes: expected an integer, received 2\.5"),
    "RBF nodes beyond the FMUs' range": (EXAMPLE.replace("[gains.rbf]\n", "[gains.rbf]\nnodes = 17\n"), DescriptionError,
                                         r"gains\.rbf: rbf_nodes must be in \[1, 16\], received 17"),
    "gain out of range": (EXAMPLE + "\n[gains.nstsmc]\neta1 = 1.5\n", DescriptionError,
                          r"gains\.nstsmc: eta1 must be in \(0, 1\), received 1\.5"),
    "SMC gain out of range": (EXAMPLE + "\n[gains.smc]\nk = -3.0\n", DescriptionError,
                              r"gains\.smc: k must be > 0, received -3\.0"),
    "LQR weight out of range": (EXAMPLE + "\n[gains.lqr]\nq = [1.0, 0.0, -2.0, 0.0]\n", DescriptionError,
                                r"gains\.lqr: q_theta must be >= 0, received -2\.0"),
    "LQR input weight out of range": (EXAMPLE + "\n[gains.lqr]\nr = 0.0\n", DescriptionError,
                                      r"gains\.lqr: r_F must be > 0, received 0\.0"),
    "LQR weights of the wrong length": (EXAMPLE + "\n[gains.lqr]\nq = [1.0, 2.0]\n", DescriptionError,
                                        r"gains\.lqr\.q: expected a list of 4 weights \(one per state x, v, theta, omega\), "
                                        r"received \[1\.0, 2\.0\]"),
    # class conditions
    "more than one input": (edit("[input]", "[[input]]") .replace("[parameters.M]", '[[input]]\nname = "T"\nunit = "N m"\n'
                                                                   'kind = "torque"\nacts_on = "theta"\n\n[parameters.M]', 1),
                            ClassError, r"the system has 2 inputs \(F, T\); class \(3\) has exactly one input U"),
}

DERIVE_CASES = {
    "G_n identically zero (Assumption 1)": (direct("1/M", "0"), r"Assumption 1 fails: G_n = G_theta is identically zero"),
    "G_n zero at the equilibrium": (direct("1/M", "sin(theta)/(M*l)"),
                                    r"Assumption 1 fails: G_n = sin\(theta\)/\(M\*l\) is 0\.0 at the equilibrium \(x = 0, theta = 0\)"),
    "G_n zero on the operating region": (edit("range = [-1.2, 1.2]", "range = [-2.0, 2.0]"),
                                         r"Assumption 1 fails on the operating region \(theta in \[-2, 2\]\)"),
    "G_1/G_n depends on q_1": (direct("1/(M*(1 + x^2/l^2))", "-cos(theta)/(M*l)"),
                               r"psi_1\(q_n\) does not exist: G_1/G_n = .* depends on x besides q_n = theta"),
    "coordinates in the wrong order": (edit(X_BLOCK + "\n" + THETA_BLOCK, THETA_BLOCK + "\n" + X_BLOCK),
                                       r"psi_1\(q_n\) does not exist: .* listing 'x' first and 'theta' last \(q_n\) would work"),
    "not an equilibrium": (edit("theta = 0.0\n\n[initial]", "theta = 0.5\n\n[initial]"),
                           r"equilibrium: \(x = 0, theta = 0\.5\) at rest is no equilibrium for any constant F"),
    "kinetic energy not quadratic in the rates": (edit(KINETIC, KINETIC[:-1] + ' + m*g*l*cos(theta)"'),
                                                  r"T is not a quadratic form in the rates \(v, omega\)"),
    "n = 3": (edit(THETA_BLOCK, '[[coordinates]]\nname = "s"\nunit = "m"\n\n' + THETA_BLOCK),
              r"n = 3 coordinates: the designer needs n = 2 .* n - 1 = 2 internal outputs .* n - 1 equations in one unknown"),
    "n = 1": (ONE_COORDINATE, r"n = 1 coordinates: .* fully actuated"),
}


@pytest.mark.parametrize("text, error, message", CASES.values(), ids=CASES)
def test_bad_description_is_refused_on_load(text, error, message):
    with pytest.raises(error, match=message):
        loads(text, "plant.toml")


@pytest.mark.parametrize("text, message", DERIVE_CASES.values(), ids=DERIVE_CASES)
def test_plant_outside_the_class_is_refused_naming_the_condition(text, message):
    with pytest.raises(ClassError, match=message):
        derive(loads(text, "plant.toml"))


def test_every_refusal_is_a_value_error_of_the_designer():
    # One hierarchy: a caller (the CLI) catches DesignError, or ValueError, for exit status 2.
    for cls in (DescriptionError, ExpressionError, DimensionError, ClassError):
        from controllers.design import DesignError

        assert issubclass(cls, DesignError) and issubclass(cls, ValueError)
