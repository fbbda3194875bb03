"""Generated code is what is plant-specific only: the generated modules of two plants share no machinery.

Issue 23: the designer used to write a second copy of the hand-written machinery (207 of the
270 lines of the generated cart-pendulum and gantry-crane laws were the same). Now the law's
logic lives once, in controllers/regular_form.py; a generated module holds data (the
declarations, the gains) and straight-line functions: no class, no branch, no loop, no call but
math's (and the runtime's quadrature where psi has no closed form). Statements the two plants'
modules share may only be the interface (imports, signatures, the unpacking of the arguments,
the returns), data, and the sympy results' arithmetic where two plants' physics coincide (the
crane is a cart with a point-mass pendulum: M + m is M + m in both); never a line of logic.
"""

import ast
from pathlib import Path

import pytest

from controllers.design import derive, law_module, load, plant_module

EXAMPLES = Path(__file__).resolve().parents[1] / "controllers" / "design" / "examples"
ARGUMENTS = {"state", "r", "params", "p1", "p2", "u"}


@pytest.fixture(scope="module")
def modules():
    out = {}
    for name in ("cart_pendulum", "gantry_crane"):
        der = derive(load(EXAMPLES / f"{name}.toml"))
        out[name] = {"laws": law_module(der), "plant": plant_module(der)}
    return out


def statements(source):
    """Every statement as text, docstrings left out; a function by its signature, then its body's statements."""
    found = []

    def walk(body):
        for node in body:
            if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant) and isinstance(node.value.value, str):
                continue
            if isinstance(node, ast.FunctionDef):
                found.append((node, f"def {node.name}({ast.unparse(node.args)})"))
                walk(node.body)
            else:
                found.append((node, ast.unparse(node)))

    walk(ast.parse(source).body)
    return found


FUNCTIONS = ("math", "numpy")  # numpy: the zero dynamics, evaluated on a whole grid at once


def is_arithmetic(node):
    """``name = expression`` of names, numbers, operators and math's functions: a sympy result, printed."""
    if not (isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name)):
        return False
    allowed = (ast.BinOp, ast.UnaryOp, ast.Name, ast.Constant, ast.Load, ast.operator, ast.unaryop)
    for sub in ast.walk(node.value):
        if isinstance(sub, ast.Call):
            if not (isinstance(sub.func, ast.Attribute) and ast.unparse(sub.func.value) in FUNCTIONS):
                return False
        elif not isinstance(sub, (*allowed, ast.Attribute)) or (isinstance(sub, ast.Attribute)
                                                             and ast.unparse(sub.value) not in FUNCTIONS):
            return False
    return True


def is_interface(node):
    """An import, a signature, __all__, a return, an argument's unpacking, module-level data."""
    if isinstance(node, (ast.Import, ast.ImportFrom, ast.FunctionDef, ast.Return)):
        return True
    if isinstance(node, ast.Assign):
        value, (target,) = node.value, node.targets
        if isinstance(target, ast.Name) and (target.id.isupper() or target.id == "__all__"):
            return True  # module-level data: names, declarations, gains
        if isinstance(value, ast.Name) and value.id in ARGUMENTS:
            return True  # x, v, theta, omega = state
        if isinstance(value, ast.Attribute) and isinstance(value.value, ast.Name) and value.value.id == "params":
            return True  # l = params.l
    return False


@pytest.mark.parametrize("kind", ["laws", "plant"])
def test_a_generated_module_is_data_and_straight_line_functions(modules, kind):
    for source in (m[kind] for m in modules.values()):
        tree = ast.parse(source)
        for node in ast.walk(tree):
            assert not isinstance(node, (ast.ClassDef, ast.If, ast.IfExp, ast.For, ast.While, ast.With, ast.Try,
                                         ast.Lambda, ast.ListComp, ast.GeneratorExp)), ast.unparse(node)
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
                assert ast.unparse(node.func.value) in FUNCTIONS, ast.unparse(node)
            elif isinstance(node, ast.Call):
                assert ast.unparse(node.func) in ("Parameter", "Interval", "gauss_legendre"), ast.unparse(node)


@pytest.mark.parametrize("kind", ["laws", "plant"])
def test_two_plants_share_no_machinery(modules, kind):
    cart, crane = (statements(m[kind]) for m in (modules["cart_pendulum"], modules["gantry_crane"]))
    crane_text = {text for _, text in crane}
    shared = [(node, text) for node, text in cart if text in crane_text]
    machinery = [text for node, text in shared if not (is_interface(node) or is_arithmetic(node))]
    arithmetic = sum(is_arithmetic(node) and not is_interface(node) for node, _ in shared)
    print(f"{kind}: {len(shared)} of {len(cart)} statements shared: {len(shared) - arithmetic} interface or data, "
          f"{arithmetic} coinciding arithmetic, {len(machinery)} machinery")
    assert machinery == []
