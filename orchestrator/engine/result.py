"""What a run gives back: :class:`Result`, the FMUs' :class:`LogMessage`, and :class:`SimulationError`.

A leaf of the engine: it imports nothing of the engine, so that the errors, the results
layer and the worker protocol can name a run's result without loading the step loops.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ..errors import OrchestratorError, unknown_name

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["LogMessage", "Result", "SimulationError"]


class LogMessage(NamedTuple):
    """A message an FMU sent through the logger callback."""

    instance: str
    status: str
    category: str
    message: str

    def __str__(self) -> str:
        return f"[{self.instance} {self.status}] {self.message}"


@dataclass(frozen=True)
class Result:
    """Recorded signals of one run.

    Attributes:
        time: the output grid t0 + (j*n)*h.
        signals: one array per recorded ``instance.variable``, aligned with ``time``.
        complete: False for the partial result of a failed run.
        log: the FMUs' log messages of the run.
    """

    time: np.ndarray
    signals: Mapping[str, np.ndarray]
    complete: bool = True
    log: tuple[LogMessage, ...] = ()

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(str(unknown_name("signal", name, self.signals))) from None

    def __contains__(self, name: object) -> bool:
        return name in self.signals

    @property
    def names(self) -> tuple[str, ...]:
        """The recorded signal names, in recording order."""
        return tuple(self.signals)

    def final(self) -> dict[str, float | int | bool]:
        """The last recorded value of every signal (empty if nothing was recorded)."""
        if not len(self.time):
            return {}
        return {name: values[-1].item() for name, values in self.signals.items()}

    def to_frame(self) -> pd.DataFrame:
        """``time`` and every signal as DataFrame columns, laid out as a sweep's ``runs/run-*.parquet``."""
        import pandas as pd  # late: worker processes never need it

        return pd.DataFrame({"time": self.time, **self.signals})

    def to_csv(self, path: str | Path) -> None:
        """Write ``time`` and every signal as CSV columns (booleans as 0/1), full precision."""
        columns = [self.time, *(np.asarray(v, dtype=np.float64) for v in self.signals.values())]
        table = np.column_stack(columns) if len(self.time) else np.empty((0, len(columns)))
        np.savetxt(path, table, fmt="%.17g", delimiter=",", header=",".join(("time", *self.signals)), comments="")


class SimulationError(OrchestratorError, RuntimeError):
    """A run failed; ``result`` holds every output row recorded before the failure.

    Attributes:
        result: the partial result (``result.complete`` is False).
        instance: the component that failed, or None when no single one is to blame.
        time: the communication time t_k of the failing call (or of the bad value).
        log: the FMUs' log messages captured during the run.
    """

    def __init__(
        self,
        message: str,
        *,
        result: Result,
        instance: str | None,
        time: float,
        log: tuple[LogMessage, ...] = (),
    ) -> None:
        super().__init__(message)
        self.result = result
        self.instance = instance
        self.time = time
        self.log = log
