"""A description the designer cannot make into FMUs is refused on loading, with one line naming the key.

The limits are controllers/design/limits.py's (stated in docs/designer.md): names that cannot
be C and Python identifiers or file names, expressions beyond the size and nesting limits,
powers whose value cannot be bounded, runs too long to make, files that are not UTF-8,
initial states outside their coordinate's range.
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import pytest

from controllers.design import DescriptionError, ExpressionError, load, loads
from controllers.design.limits import MAX_DEPTH, MAX_EXPONENT, MAX_EXPRESSION, MAX_NAME, MAX_STOP_TIME
from orchestrator.cli import main

EXAMPLE = (Path(__file__).resolve().parents[1] / "controllers" / "design" / "examples" / "cart_pendulum.toml").read_text()
NAME = 'name = "CartPendulum"'
POTENTIAL = 'potential = "m*g*l*cos(theta)"'
PATIENCE = 5.0  # [s] a refusal is immediate; a hang or a deep recursion would take far longer


def edit(old: str, new: str) -> str:
    assert old in EXAMPLE, old
    return EXAMPLE.replace(old, new, 1)


def potential(text: str) -> str:
    return edit(POTENTIAL, f'potential = "{text}"')


CASES = {
    # names
    "a Python keyword as the plant's name": (edit(NAME, 'name = "None"'), r"^name: 'None' is a Python keyword"),
    "True": (edit(NAME, 'name = "True"'), r"^name: 'True' is a Python keyword"),
    "a builtin": (edit(NAME, 'name = "Exception"'), r"^name: 'Exception' is a Python builtin"),
    "not ASCII": (edit(NAME, 'name = "Pendule\u00c9"'), r"^name: 'Pendule\u00c9' is not an ASCII identifier"),
    "too long": (edit(NAME, f'name = "C{"a" * MAX_NAME}"'),
                 rf"^name: a name of {MAX_NAME + 1} characters; expected at most {MAX_NAME}"),
    "a coordinate not ASCII": (edit('name = "theta"', 'name = "\u03b8"').replace("cos(theta)", "cos(\u03b8)"),
                               r"^coordinates\[1\]\.name: '\u03b8' is not an ASCII identifier"),
    "a builtin parameter": (edit("[parameters.M]", "[parameters.max]"), r"^parameters\.max: 'max' is a Python builtin"),
    # expressions
    "thousands of nested parentheses": (potential("(" * 3000 + "m*g*l" + ")" * 3000),
                                        rf"dynamics\.potential, column {MAX_DEPTH + 1} of .*: nested more than "
                                        rf"{MAX_DEPTH} levels deep"),
    "thousands of unary signs": (potential("-" * 3000 + "m*g*l"), rf"nested more than {MAX_DEPTH} levels deep"),
    "a long tower of powers": (potential("m*g*l*" + "^".join(["1"] * 2000)), rf"nested more than {MAX_DEPTH} levels"),
    "too long an expression": (potential("+".join(["m*g*l"] * 2000)),
                               rf"dynamics\.potential: an expression of 11999 characters; expected at most "
                               rf"{MAX_EXPRESSION}"),
    "9^9^9^9": (potential("m*g*l*9^9^9^9"), r"column 10 of 'm\*g\*l\*9\^9\^9\^9': 9\^387420489 cannot be bounded: "
                                            r"its value is about 10\^3\.7e\+08"),
    "a constant power below any double": (potential("m*g*l*(1/10)^400"), r"cannot be bounded: its value is about 10\^-400"),
    "a huge exponent of a variable": (potential("m*g*l*cos(theta)^(2^20)"),
                                      rf"the exponent 1048576 is beyond ±{MAX_EXPONENT}"),
    "a number beyond a double": (potential("m*g*l*1e999999999"), r"the number 1e999999999 is beyond the range of a double"),
    "a number below a double": (potential("m*g*l*1e-999999999"), r"the number 1e-999999999 is beyond the range"),
    # values that cannot be run
    "stop_time 1e12": (edit(NAME, f"{NAME}\nstop_time = 1e12"),
                       rf"^stop_time: expected a run length of at most {MAX_STOP_TIME:g} s .*received 1000000000000\.0"),
    "an initial state outside its range": (edit("theta = 0.3", "theta = 1.5"),
                                           r"^initial\.theta: expected a value in coordinates\.range \[-1\.2, 1\.2\] of "
                                           r"'theta', received 1\.5"),
}


@pytest.mark.parametrize("text, message", CASES.values(), ids=CASES)
def test_a_description_beyond_the_limits_is_refused_at_once_naming_the_key(text: str, message: str) -> None:
    start = time.monotonic()
    with pytest.raises(DescriptionError, match=message) as refused:
        loads(text, "plant.toml")
    assert time.monotonic() - start < PATIENCE
    assert "\n" not in str(refused.value) and len(str(refused.value)) < 400  # one readable line


def test_the_limits_leave_room_for_what_a_plant_needs() -> None:
    # 100 levels (the cos among them), a 64-character name, a power of constants near a double's range and the longest run all load.
    plant = loads(edit(NAME, f'name = "C{"a" * (MAX_NAME - 1)}"\nstop_time = {MAX_STOP_TIME!r}').replace(
        POTENTIAL, f'potential = "{"(" * (MAX_DEPTH - 2)}m*g*l*cos(theta){")" * (MAX_DEPTH - 2)} + 0*m*g*l*10^300"'),
        "plant.toml")
    assert plant.stop_time == MAX_STOP_TIME and len(plant.name) == MAX_NAME


ENCODINGS = {
    "Latin-1": EXAMPLE.replace("# ", "# \u00e9 ", 1).encode("latin-1"),
    "UTF-16": EXAMPLE.encode("utf-16"),
    "random bytes": bytes(range(128, 256)) * 8,
}


@pytest.mark.parametrize("data", ENCODINGS.values(), ids=ENCODINGS)
def test_a_file_that_is_not_utf8_is_refused_as_such(data: bytes, tmp_path: Path) -> None:
    path = tmp_path / "plant.toml"
    path.write_bytes(data)
    with pytest.raises(DescriptionError, match=rf"^{path}: not UTF-8 \(byte \d+ is .*\); expected a TOML file in UTF-8"):
        load(path)


def test_a_utf8_file_with_a_byte_order_mark_loads_as_without(tmp_path: Path) -> None:
    path = tmp_path / "plant.toml"
    path.write_bytes(b"\xef\xbb\xbf" + EXAMPLE.encode("utf-8"))
    assert load(path).name == "CartPendulum"


@pytest.mark.parametrize("case", ["9^9^9^9", "a Python keyword as the plant's name", "stop_time 1e12"])
def test_orchestrate_design_refuses_with_exit_2_one_line_and_writes_nothing(case: str, tmp_path: Path,
                                                                            capsys: pytest.CaptureFixture) -> None:
    (tmp_path / "plant.toml").write_text(CASES[case][0], encoding="utf-8")
    before = sorted(tmp_path.iterdir())
    assert main(["design", str(tmp_path / "plant.toml"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("orchestrate: error: ") and "Traceback" not in err, err
    assert sorted(tmp_path.iterdir()) == before


DESIGN_OUTPUTS = {
    # case: (--out, preparation, message)
    "the empty string": ("", None, r"--out: received an empty path; expected a file or folder name"),
    "a dangling link": ("gone", lambda d: (d / "gone").symlink_to(d / "nowhere"),
                        r"--out gone: gone is a symbolic link to .*nowhere, which does not exist"),
    "under a file": ("plant.toml/out", None, r"--out plant\.toml/out cannot be created: .*plant\.toml is a file"),
    "on procfs": ("/proc/design", None, r"--out /proc/design cannot be written: /proc is on the kernel's virtual file "
                                        r"system proc"),
}


@pytest.mark.parametrize("case", DESIGN_OUTPUTS)
def test_an_unusable_design_folder_is_refused_before_the_derivation(case: str, tmp_path: Path,
                                                                     capsys: pytest.CaptureFixture,
                                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    out, prepare, message = DESIGN_OUTPUTS[case]
    (tmp_path / "plant.toml").write_text(EXAMPLE, encoding="utf-8")
    if prepare:
        prepare(tmp_path)
    monkeypatch.chdir(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    start = time.monotonic()
    assert main(["design", "plant.toml", "--out", out]) == 2
    assert time.monotonic() - start < PATIENCE  # no derivation ran (it takes some 10 s)
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and re.search(message, err), err
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_a_design_never_overwrites_its_own_description(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    # The case: design out/tune.toml --out out would have replaced the description with the tune file.
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "tune.toml").write_text(EXAMPLE, encoding="utf-8")
    assert main(["design", str(tmp_path / "out" / "tune.toml"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert re.search(r"the design would overwrite its description .*out/tune\.toml with its tune\.toml", err), err
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["tune.toml"]
    assert (tmp_path / "out" / "tune.toml").read_text(encoding="utf-8") == EXAMPLE


@pytest.mark.parametrize("name, message", [
    ("Import", r"^name: 'Import' makes the generated Import\.py invalid Python \(invalid syntax\)"),
    ("Declared", r"^name: 'Declared' makes the generated Declared\.py define 'Declared', a name it imports"),
])
def test_a_name_that_breaks_a_generated_module_is_refused_before_writing(name: str, message: str,
                                                                         tmp_path: Path) -> None:
    # Found by compiling what would be written: a package named after a keyword, a class over an import.
    from fmus.design import DesignError, design

    (tmp_path / "plant.toml").write_text(edit(NAME, f'name = "{name}"'), encoding="utf-8")
    with pytest.raises(DesignError, match=message):
        design(tmp_path / "plant.toml", tmp_path / "out")
    assert [p.name for p in tmp_path.iterdir()] == ["plant.toml"]
