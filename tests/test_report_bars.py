"""The report's per-category bar plot draws groups of equal values (min = mean = max)."""

from pathlib import Path

import pandas as pd

from orchestrator.results.report.plots import by


def test_bars_of_equal_values_are_drawn(tmp_path: Path) -> None:
    # The mean of three 0.1 is 1.4e-17 above their max: the error bar's upper arm came out
    # negative and matplotlib refused it (seen on sweeps/cart_pendulum_sampling.toml).
    frame = pd.DataFrame({"system": ["a"] * 3 + ["b"] * 2, "u.peak": [0.1] * 3 + [1.0, 2.0]})
    assert frame[frame.system == "a"]["u.peak"].mean() > 0.1
    (tmp_path / "plots").mkdir()
    path = by(tmp_path, "system", frame, ["u.peak"])
    assert path == tmp_path / "plots" / "metrics_by_system.png" and path.stat().st_size > 0
