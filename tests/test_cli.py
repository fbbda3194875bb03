"""The command line's own manners: its version, its usage lines, its counts."""

from __future__ import annotations

from importlib.metadata import version

import pytest

from orchestrator.cli import main
from orchestrator.errors import counted


def test_version_names_the_installed_package(capsys: pytest.CaptureFixture) -> None:
    with pytest.raises(SystemExit) as stopped:
        main(["--version"])
    assert stopped.value.code == 0
    assert capsys.readouterr().out.strip() == f"orchestrate {version('nstsmc-cosim')}"


def test_sweep_usage_names_the_file_once(capsys: pytest.CaptureFixture) -> None:
    with pytest.raises(SystemExit):
        main(["sweeps/cart_pendulum_paper.toml", "--help"])
    usage = " ".join(capsys.readouterr().out.split("\n\n")[0].split())  # argparse wraps it at 80 columns
    assert usage == ("usage: orchestrate [-h] [--out DIR] [--fresh] [--workers N] [--junit FILE.xml] "
                     "[--engine LOOP] FILE.toml")


@pytest.mark.parametrize(("n", "text"), [(0, "0 runs"), (1, "1 run"), (2, "2 runs"), (40, "40 runs")])
def test_counts_agree_in_number(n: int, text: str) -> None:
    assert counted(n, "run") == text
