"""What one run produced, as a worker process sends it and the results folder records it.

A leaf with numpy only: worker processes import it without the results folder's pandas and pyarrow.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Outcome"]


@dataclass(frozen=True)
class Outcome:
    """What a run produced.

    Attributes:
        run: the run id.
        ok: True if the run completed.
        error: why it failed ('' if ok).
        wall_time: seconds spent in ``Simulator.run`` (NaN when it never started).
        time: the recorded times (partial for a failed run, possibly empty).
        signals: the recorded signals, aligned with ``time``.
    """

    run: int
    ok: bool
    error: str = ""
    wall_time: float = float("nan")
    time: np.ndarray = field(default_factory=lambda: np.empty(0))
    signals: Mapping[str, np.ndarray] = field(default_factory=dict)
