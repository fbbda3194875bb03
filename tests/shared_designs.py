"""The shipped design examples through ``orchestrate design``, once per test session (tests/conftest.py).

test_native, test_design_command and test_design_twolink read the same designs (the FMUs, the
native twins, the command's lines and its check run); each costs a derivation, eight FMU builds
and a check run, so it is made once and shared read-only.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import os
from pathlib import Path

import pytest

__all__ = ["EXAMPLES", "DEFAULT_FOLDER", "Designed", "design_example"]

EXAMPLES = Path(__file__).resolve().parents[1] / "controllers" / "design" / "examples"
DEFAULT_FOLDER = ("gantry_crane",)  # designed without --out: the default ./<snake name>/ is proved on it


@dataclasses.dataclass(frozen=True)
class Designed:
    """What ``orchestrate design EXAMPLE`` (progress on, native twins, check run) did."""

    status: int  # its exit status
    out: str  # its stdout
    err: str  # its stderr (the progress lines)
    folder: Path  # the design folder (absolute)
    made: object  # the fmus.design.Design the command wrote (absolute paths); None if it wrote none


def _absolute(made, base: Path):
    """``made`` (a fmus.design.Design) with its relative paths taken from ``base``."""
    def fix(value):
        if isinstance(value, Path):
            return value if value.is_absolute() else base / value
        if isinstance(value, tuple) and value and all(isinstance(v, Path) for v in value):
            return tuple(fix(v) for v in value)
        if isinstance(value, dict) and value and all(isinstance(v, Path) for v in value.values()):
            return {k: fix(v) for k, v in value.items()}
        return value

    return dataclasses.replace(made, **{f.name: fix(getattr(made, f.name)) for f in dataclasses.fields(made)})


def _through_the_command(example: str, where: Path) -> Designed:
    """Run ``orchestrate design`` in-process from ``where``; the Design it writes is caught on its way out."""
    from fmus import design as designer
    from orchestrator import cli

    real, caught = designer.design, []

    def spy(*args, **kwargs):
        caught.append(real(*args, **kwargs))
        return caught[-1]

    description = EXAMPLES / f"{example}.toml"
    default = example in DEFAULT_FOLDER
    argv = ["design", str(description)] + ([] if default else ["--out", str(where / example)])
    out, err, here = io.StringIO(), io.StringIO(), os.getcwd()
    with pytest.MonkeyPatch.context() as patch, contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        patch.setattr(designer, "design", spy)
        os.chdir(where)  # the default folder is made in the current one
        try:
            status = cli.main(argv)
        finally:
            os.chdir(here)
    folder = where / (designer.default_folder(description) if default else example)
    return Designed(status, out.getvalue(), err.getvalue(), folder, _absolute(caught[0], where) if caught else None)


def design_example(root: Path, example: str) -> Designed:
    """``example`` designed through the command in ``root/example/``."""
    where = root / example
    where.mkdir(parents=True)
    return _through_the_command(example, where)
