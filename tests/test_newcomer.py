"""What a new user tripped over (issue 28, part 3): each error blames the right thing and names the fix."""

from __future__ import annotations

import shutil
import subprocess
import uuid
from pathlib import Path

import pytest

from controllers.design.description import EXAMPLES, examples, load
from controllers.design.errors import DescriptionError
from fmus.design import _ignore_in_project
from orchestrator.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_a_shipped_example_is_found_by_name_from_any_folder_even_beside_its_design_folder(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "gantry_crane").mkdir()  # what a first design leaves here
    plant = load("gantry_crane")
    assert plant.name == "GantryCrane" and Path(plant.source) == EXAMPLES / "gantry_crane.toml"
    assert set(examples()) >= {"cart_pendulum", "gantry_crane", "inertia_wheel_pendulum", "tora"}


def test_a_name_that_is_neither_file_nor_example_lists_the_examples(capsys: pytest.CaptureFixture) -> None:
    with pytest.raises(DescriptionError, match=r"'gantry_cran': No such file or directory; expected a description "
                                               r"file or a shipped example's name \(acrobot, cart_pendulum, gantry_crane"):
        load("gantry_cran")
    assert main(["design", "gantry_cran", "--out", "nowhere"]) == 2
    assert ", ".join(examples()) in capsys.readouterr().err


def test_a_design_folder_inside_the_checkout_ignores_itself() -> None:
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    folder = ROOT / "results" / f"design-{uuid.uuid4().hex}" / "gantry_crane"
    try:
        folder.mkdir(parents=True)
        _ignore_in_project(folder)
        (folder / "GantryCrane.fmu").write_bytes(b"")
        ignored = subprocess.run(["git", "check-ignore", "-q", "--no-index", str(folder / "GantryCrane.fmu")],
                                 cwd=ROOT, capture_output=True)
        assert ignored.returncode == 0
        assert (folder / ".gitignore").read_text(encoding="utf-8").splitlines()[-1] == "*"
    finally:
        shutil.rmtree(folder.parent, ignore_errors=True)


def test_a_design_folder_outside_the_checkout_is_left_as_the_user_keeps_it(tmp_path: Path) -> None:
    _ignore_in_project(tmp_path)
    assert not (tmp_path / ".gitignore").exists()


def test_a_step_size_that_misfits_the_files_output_interval_is_blamed_on_the_option(
        capsys: pytest.CaptureFixture) -> None:
    assert main(["run", "cart_pendulum_nstsmc", "--step-size", "0.0015"]) == 2
    err = capsys.readouterr().err
    assert err == ("orchestrate: error: --step-size 0.0015: the system's output_interval = 0.01 s is not a whole "
                   "number of steps (6.66667); pass --output-interval too (a multiple of the step, e.g. "
                   "--output-interval 0.0105), or choose a step that divides 0.01 s (e.g. --step-size 0.00142857)\n")
    # Both suggestions run: 0.0105 = 7 x 0.0015, and 0.01 = 7 x 0.00142857...
    assert main(["run", "cart_pendulum_nstsmc", "--step-size", "0.0015", "--output-interval", "0.0105",
                 "--stop-time", "0.105"]) == 0
    assert "t = 0.105 s, 11 rows" in capsys.readouterr().out


@pytest.mark.parametrize(("file", "message"), [
    ("sweeps/cart_pendulum_paper.toml", "is a sweep file; export-fmu takes one system (a built-in name, a system "
                                        "file or an .ssp): give its system file, or export the sweep's runs with "
                                        "orchestrate export-ssp "),
    ("sweeps/tune_cart_pendulum.toml", "is a tune file; export-fmu takes one system (a built-in name, a system file "
                                       "or an .ssp): give its system file\n"),
])
def test_export_fmu_of_a_study_file_names_the_command_that_takes_it(
        tmp_path: Path, capsys: pytest.CaptureFixture, file: str, message: str) -> None:
    assert main(["export-fmu", str(ROOT / file), str(tmp_path / "x.fmu")]) == 2
    err = capsys.readouterr().err
    assert message in err and "unknown key" not in err
    assert not (tmp_path / "x.fmu").exists()
