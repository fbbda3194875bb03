"""The built-in systems: TOML system files addressed by name.

:func:`builtin_folder` is the one place that knows where they are (today the package
``orchestrator.systems``); the names and the files both come from it, so pointing it
elsewhere moves every built-in system at once.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path

from ..errors import unknown_name

__all__ = ["builtin_folder", "builtin_systems", "builtin_file"]


def builtin_folder() -> Traversable:
    """The folder of the built-in system files (``<name>.toml``)."""
    return resources.files("orchestrator.systems")


def builtin_systems() -> tuple[str, ...]:
    """Names of the built-in systems."""
    return tuple(sorted(p.name[: -len(".toml")] for p in builtin_folder().iterdir() if p.name.endswith(".toml")))


@contextlib.contextmanager
def builtin_file(name: str) -> Iterator[Path]:
    """The file of the built-in system ``name``, as a path while the context lasts.

    Raises:
        ConfigError: no built-in system of that name (the closest names suggested).
    """
    names = builtin_systems()
    if name not in names:
        raise unknown_name("built-in system", name, names, "(or give a path to a .toml file)")
    with resources.as_file(builtin_folder() / f"{name}.toml") as path:
        yield path
