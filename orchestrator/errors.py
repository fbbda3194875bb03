"""Exceptions of the orchestrator (built on builtins, as python-control does).

``ConfigError`` is a ``ValueError``: the system, a file or a name is wrong and nothing ran.
``OutputError`` is an ``OSError``: results could not be written (a folder turned read-only,
a full disk); what was written before stays as it was. ``SimulationError`` (a
``RuntimeError``: a run started and failed) lives beside the result it carries, in
:mod:`orchestrator.engine.result`, so that this module needs nothing above it.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

__all__ = ["OrchestratorError", "ConfigError", "OutputError", "unknown_name", "counted"]


class OrchestratorError(Exception):
    """Base class of every error raised by :mod:`orchestrator`."""


class ConfigError(OrchestratorError, ValueError):
    """A system, a file or a name is invalid; the message says expected vs received."""


class OutputError(OrchestratorError, OSError):
    """A result could not be written; the message names the file and why. Nothing written before is lost."""


def unknown_name(kind: str, received: str, valid: Iterable[str], where: str = "") -> ConfigError:
    """Build the error for a name that is not one of ``valid``, suggesting the closest ones.

    Args:
        kind: what the name denotes, e.g. ``"variable of plant"``.
        received: the name as given.
        valid: every valid name.
        where: where the name was given, e.g. ``"in connection plant.x -> ctrl.x"``.
    """
    valid = sorted(valid)
    close = difflib.get_close_matches(received, valid, n=3, cutoff=0.5)
    place = f" {where}" if where else ""
    if close:
        hint = "did you mean " + " or ".join(repr(c) for c in close) + "?"
    elif len(valid) <= 12:
        hint = "expected one of " + ", ".join(repr(v) for v in valid) if valid else "there are none"
    else:
        hint = f"expected one of {len(valid)} names: " + ", ".join(repr(v) for v in valid[:12]) + ", ..."
    return ConfigError(f"unknown {kind} {received!r}{place}; {hint}")


def counted(n: int, noun: str) -> str:
    """``n`` with ``noun`` agreeing in number, for messages: ``"1 run"``, ``"4 runs"``."""
    return f"{n} {noun}" + ("" if n == 1 else "s")
