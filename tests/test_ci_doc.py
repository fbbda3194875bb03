"""docs/ci.md as a user follows it: its files, the CI files' commands run in a fresh folder, its printed output.

The files come from the page (a fenced block after a line ending in "`ci/NAME`:"), the commands
from its two CI files (which must be the same), the expected output from its console blocks.
The project's CartPendulum.fmu stands in for the user's MyCart.fmu. The default suite runs the
commands with the project's own environment in place of the two install commands; the
benchmark runs those too, on a fresh venv and a fresh clone (3 min of pip install, 8 min in all on a
busy machine).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
PAGE = (ROOT / "docs" / "ci.md").read_text(encoding="utf-8")
BLOCK = re.compile(r"```(\w+)\n(.*?)```", re.S)
INSTALL = ("python -m venv .venv", ".venv/bin/pip install ./nstsmc-cosim")


def _blocks(kind: str) -> list[tuple[str, str]]:
    """(the text before it, the block) of every fenced block of ``kind``."""
    return [(PAGE[:m.start()].rstrip().rsplit("\n", 1)[-1], m.group(2)) for m in BLOCK.finditer(PAGE)
            if m.group(1) == kind]


def _files() -> dict[str, str]:
    files = {}
    for caption, text in _blocks("toml"):
        name = re.search(r"`(ci/[\w.]+)`:$", caption)
        if name:
            files[name.group(1)] = text
    return files


def _commands() -> list[str]:
    github, gitlab = (yaml.safe_load(text) for _, text in _blocks("yaml"))
    steps = github["jobs"]["checks"]["steps"]
    runs = [line for step in steps if "run" in step for line in step["run"].strip().splitlines()]
    assert runs == gitlab["cosim-checks"]["script"], "the GitHub and GitLab jobs must run the same commands"
    return runs


def _consoles() -> dict[str, str]:
    """Shown command (without ``orchestrate``'s path) -> the stdout the page shows."""
    shown = {}
    for _, text in _blocks("console"):
        command, _, output = text.partition("\n")
        shown[command.removeprefix("$ ")] = output
    return shown


def _normal(text: str, folder: Path) -> str:
    """Output without what differs between machines: the folder and the wall time."""
    text = text.replace(f"{folder}/", "")
    return re.sub(r"now in [0-9.]+ s\)", "now in N s)", text)


def _lay_out(folder: Path, plant_fmu: Path) -> None:
    for name, text in _files().items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_text(text, encoding="utf-8")
    shutil.copy(plant_fmu, folder / "ci" / "MyCart.fmu")


def _run(command: str, folder: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH")}
    return subprocess.run(["bash", "-c", command], cwd=folder, capture_output=True, text=True, env=env,
                          timeout=1200)


def _follow(folder: Path, commands: list[str]) -> None:
    """Run the CI commands in order as the runner does, then the page's failing example, and compare."""
    consoles = _consoles()
    for command in commands:
        done = _run(command, folder)
        assert done.returncode == 0, f"{command}: exit {done.returncode}\n{done.stderr[-3000:]}"
        shown = command.removeprefix(".venv/bin/")
        if shown in consoles:
            assert _normal(done.stdout, folder) == _normal(consoles[shown], folder)
    assert (folder / "checks.xml").is_file()
    failing = next(c for c in consoles if "heavier" in c)
    done = _run(f".venv/bin/{failing}", folder)
    assert done.returncode == 3, done.stderr[-3000:]
    assert _normal(done.stdout, folder) == _normal(consoles[failing], folder)
    assert done.stderr.rstrip().endswith(
        f"orchestrate: 3 check results failed (exit status 3); the results are kept in "
        f"{folder}/results/my_cart_heavier")
    report = (folder / "checks.xml").read_text(encoding="utf-8")
    assert report.count("<testcase ") == 13 and report.count("<failure ") == 3
    assert '<failure message="run 1: controller.F.peak = 88.4, expected &lt;= 80"' in report


def test_the_page_gives_every_file_and_one_set_of_commands() -> None:
    assert set(_files()) == {"ci/my_loop.toml", "ci/checks.toml", "ci/heavier.toml"}
    commands = _commands()
    assert commands[:2] == list(INSTALL)
    assert {c.removeprefix(".venv/bin/") for c in commands[2:]} <= set(_consoles()) | {
        "orchestrate build CartPendulumNSTSMC"}


def test_the_ci_commands_after_the_install(tmp_path: Path, built) -> None:
    """The page's commands with this environment standing in for the runner's fresh install."""
    _lay_out(tmp_path, built("CartPendulum"))
    (tmp_path / ".venv").symlink_to(Path(sys.prefix))
    commands = _commands()
    assert commands[:2] == list(INSTALL)
    _follow(tmp_path, commands[2:])


@pytest.mark.benchmark  # a fresh venv installs every dependency: 3 min of pip install, 8 min in all here
def test_the_ci_commands_on_a_fresh_venv_and_clone(tmp_path: Path, built) -> None:
    _lay_out(tmp_path, built("CartPendulum"))
    clone = subprocess.run(["git", "clone", "--quiet", "--depth", "1", f"file://{ROOT}", "nstsmc-cosim"],
                           cwd=tmp_path, capture_output=True, text=True)
    assert clone.returncode == 0, clone.stderr
    _follow(tmp_path, _commands())
