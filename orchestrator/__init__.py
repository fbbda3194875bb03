"""Co-simulation of FMI 2.0 FMUs: systems from TOML, a fixed-step master, the CLI."""

from .engine import LogMessage, Result, Simulator, simulate
from .errors import ConfigError, OrchestratorError, SimulationError
from .system import (
    Component,
    Connection,
    MasterSettings,
    System,
    builtin_systems,
    check_system,
    load_system,
)

__all__ = [
    "LogMessage",
    "Result",
    "Simulator",
    "simulate",
    "ConfigError",
    "OrchestratorError",
    "SimulationError",
    "Component",
    "Connection",
    "MasterSettings",
    "System",
    "builtin_systems",
    "check_system",
    "load_system",
]
