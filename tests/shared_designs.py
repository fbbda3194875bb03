"""The shipped design examples through ``orchestrate design``, once per test session (tests/conftest.py).

test_native, test_design_command and test_design_twolink read the same designs (the FMUs, the
native twins, the command's lines and its check run); each costs a derivation, eight FMU builds
and a check run, so it is made once and shared read-only. Under pytest-xdist the workers share
it through the controller's temporary folder: the first to ask designs it under a lock, the
others read what it left (its outcome pickled beside the folder, without the derivation).
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import io
import os
import pickle
from pathlib import Path

import pytest

__all__ = ["EXAMPLES", "DEFAULT_FOLDER", "Designed", "designed_once"]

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


def designed_once(root: Path, example: str) -> Designed:
    """``example`` designed in ``root/example/``, or read from there if a process sharing ``root`` did it."""
    where = root / example
    where.mkdir(parents=True, exist_ok=True)
    with open(root / f".{example}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        done = where / "designed.pickle"
        if done.exists():
            return pickle.loads(done.read_bytes())
        made = _through_the_command(example, where)
        # The derivation (sympy, Design.derived) stays in this process: the others get the files.
        kept = made if made.made is None else dataclasses.replace(made, made=dataclasses.replace(made.made, derived=None))
        done.write_bytes(pickle.dumps(kept))
        return made
