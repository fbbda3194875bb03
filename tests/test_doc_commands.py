"""The docs' shown commands, run as a reader runs them, and the numbers they print compared with the page.

Every fenced block of docs/*.md with ``$ command`` lines is a transcript: each command is run
with bash in a fresh folder that links the project's ``controllers/``, ``sweeps/`` and
``docs/``, in page order (a later command sees what an earlier one wrote), and each line the
page shows under it must appear in its output (stdout, then stderr), in order, other lines
allowed between them (progress lines, build notes, a ``...`` the page leaves out). Numbers are
compared to the digits the page shows, except wall times (``in 0.603 s``) and values below
1e-10, which must only stay below it (round-off differs between machines); ``<here>`` stands
for the folder.

Coverage, by marker:
- default suite: each page's commands but the slow ones (:data:`SLOW`): in
  own-underactuated-plant.md the untuned crane's design, its run, and the refused description;
- ``-m benchmark``: every command of those pages, the tuning and the designs after it
  included (the tune alone takes minutes).
Pages whose transcripts have their own test: ci.md (tests/test_ci_doc.py, which also writes
the files those commands need). Commands in ``sh`` blocks without a transcript are not run
here: their numbers sit in tables that the studies' own tests pin (named on each page).
"""

from __future__ import annotations

import math
import os
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
OWN_TEST = {"ci.md"}
# The tunings, the designs of the shipped (tuned) examples, and what reads the tuned design.
SLOW = re.compile(r"orchestrate tune |orchestrate design controllers/design/examples/(tora|gantry_crane)\.toml|"
                  r"gantry_crane/sweep\.toml|report results/gantry_crane_sweep")
LINKED = ("controllers", "sweeps", "docs")
BLOCK = re.compile(r"```\w*\n(.*?)```", re.S)
NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")
WALL = re.compile(r"\bin [0-9.]+ s\b")
TINY = 1e-10


def transcripts(page: Path) -> list[tuple[str, list[str]]]:
    """(command, the lines shown under it) of every ``$`` line of ``page``, in page order."""
    steps: list[tuple[str, list[str]]] = []
    for block in BLOCK.findall(page.read_text(encoding="utf-8")):
        if not any(line.startswith("$ ") for line in block.splitlines()):
            continue
        for line in block.splitlines():
            if line.startswith("$ "):
                steps.append((line[2:], []))
            elif steps and line.strip() and line.strip() != "...":
                steps[-1][1].append(line)
    return steps


PAGES = [p for p in sorted((ROOT / "docs").glob("*.md")) if p.name not in OWN_TEST and transcripts(p)]


def _same_number(shown: str, got: str) -> bool:
    e, a = float(shown), float(got)
    if abs(e) < TINY:
        return abs(a) < TINY
    mantissa = shown.lower().split("e")[0].lstrip("+-")
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    exponent = int(shown.lower().split("e")[1]) if "e" in shown.lower() else 0
    half = 0.5 * 10.0 ** (exponent - decimals)  # half a unit of the last shown digit
    return abs(a - e) <= half * (1 + 1e-9) or math.isclose(a, e, rel_tol=1e-12)


def _matches(shown: str, got: str) -> bool:
    shown, got = WALL.sub("in N s", shown), WALL.sub("in N s", got)
    if NUMBER.sub("#", shown) != NUMBER.sub("#", got):
        return False
    return all(_same_number(e, a) for e, a in zip(NUMBER.findall(shown), NUMBER.findall(got)))


def _follow(page: Path, folder: Path, skip_slow: bool) -> int:
    for name in LINKED:
        (folder / name).symlink_to(ROOT / name)
    env = {k: v for k, v in os.environ.items() if k not in ("COLUMNS",)}
    status, ran = 0, 0
    for command, shown in transcripts(page):
        if skip_slow and SLOW.search(command):
            continue
        command = command.replace("$?", str(status))
        done = subprocess.run(["bash", "-c", command], cwd=folder, capture_output=True, text=True, env=env,
                              timeout=3600)
        status, ran = done.returncode, ran + 1
        lines = [line.replace(str(folder), "<here>") for line in (done.stdout + done.stderr).splitlines()]
        at = 0
        for expected in shown:
            while at < len(lines) and not _matches(expected, lines[at]):
                at += 1
            assert at < len(lines), (f"{page.name}: `{command}` (exit {status}) printed no line like\n  {expected}\n"
                                     f"after the ones before it; it printed:\n  " + "\n  ".join(lines[-40:]))
            at += 1
    return ran


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_the_pages_fast_commands_print_what_it_shows(page: Path, tmp_path: Path) -> None:
    assert _follow(page, tmp_path, skip_slow=True) >= 1


@pytest.mark.benchmark  # the tunings and the designs of several examples: many minutes on 2 cores
@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_command_of_the_page_prints_what_it_shows(page: Path, tmp_path: Path) -> None:
    assert _follow(page, tmp_path, skip_slow=False) == len(transcripts(page))


def test_numbers_are_compared_to_the_shown_digits() -> None:
    assert _matches("objective 5.37 (defaults: 5.53)", "objective 5.374 (defaults: 5.5349)")
    assert not _matches("objective 5.37 (defaults: 5.53)", "objective 5.24 (defaults: 5.53)")
    assert _matches("max |y - y*| = 3.11e-14 m", "max |y - y*| = 1.2e-15 m")
    assert not _matches("max |y - y*| = 3.11e-14 m", "max |y - y*| = 2e-3 m")
    assert _matches("9 runs now in 2.6 s)", "9 runs now in 14.2 s)")
    assert not _matches("t = 15 s, 1501 rows", "t = 15 s, 1500 rows")
