"""Co-simulation of FMI 2.0 and FMI 3.0 Co-Simulation FMUs: systems from TOML or SSP, a fixed-step master, the CLI, the Python API.

The layers and what each may import: docs/design.md.

The Python API (:mod:`orchestrator.api`: :func:`read_sweep`, :func:`read_tune`,
:func:`read_results`, :func:`simulate`, docs/python-api.md) is imported on first use, so that
the worker processes, which import this package, do not load pandas, pyarrow and scipy.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from .engine.result import LogMessage, Result, SimulationError
from .engine.simulator import Simulator
from .errors import ConfigError, OrchestratorError, OutputError
from .system.builtin import builtin_systems
from .system.check import check_system
from .system.loader import load_system
from .system.model import Component, Connection, MasterSettings, System

if TYPE_CHECKING:
    from .api import Results, Sweep, Tuning, read_results, read_sweep, read_tune, simulate

_API = ("Results", "Sweep", "Tuning", "read_results", "read_sweep", "read_tune", "simulate")

__all__ = [
    "LogMessage",
    "Result",
    "Simulator",
    "ConfigError",
    "OrchestratorError",
    "OutputError",
    "SimulationError",
    "Component",
    "Connection",
    "MasterSettings",
    "System",
    "builtin_systems",
    "check_system",
    "load_system",
    *_API,
]


def __getattr__(name: str) -> Any:
    if name in _API:
        return getattr(importlib.import_module(".api", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_API})  # tab completion in a notebook lists the API before its first use
