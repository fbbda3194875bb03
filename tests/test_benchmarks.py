"""Smoke tests of the benchmark scripts: each runs with --quick and prints finite numbers and its ratios.

Marked ``benchmark``, so the default run leaves them out (pyproject's addopts); run them with
``python -m pytest -m benchmark tests/test_benchmarks.py``. No timing is asserted: the
numbers depend on the machine and its load.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"
SCRIPTS = sorted(p for p in BENCHMARKS.glob("*.py") if p.name != "common.py")
TIMEOUT = 1800  # [s] per script in --quick mode, on a loaded 2-core machine


@pytest.mark.benchmark
@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.stem)
def test_quick_run_prints_finite_numbers_and_ratios(script: Path) -> None:
    done = subprocess.run([sys.executable, str(script), "--quick"], capture_output=True, text=True,
                          timeout=TIMEOUT, cwd=BENCHMARKS.parent)
    assert done.returncode == 0, done.stderr
    out = done.stdout
    assert re.search(r"^ratio", out, re.MULTILINE), out  # every script ends with its ratios
    assert re.search(r"\d\.\d\dx\b", out), out
    assert not re.search(r"\b(nan|inf)\b", out, re.IGNORECASE), out
