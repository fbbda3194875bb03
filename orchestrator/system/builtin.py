"""The built-in systems: TOML system files addressed by name.

They ship in the plant folders of the FMU side, ``fmus/<plant>/systems/<name>.toml``, next to
the FMUs they connect, so that adding a plant is adding a folder. They are read as package data
(no Python of ``fmus`` runs but its ``__init__``); :func:`builtin_files` is the one place that
knows where they are.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path

from ..errors import ConfigError, unknown_name

__all__ = ["builtin_files", "builtin_systems", "builtin_file"]


def builtin_files(root: Traversable | None = None) -> dict[str, Traversable]:
    """Name -> file of every built-in system: ``<plant>/systems/<name>.toml`` under ``root``
    (default: the package ``fmus``).

    Raises:
        ConfigError: two plant folders ship a system of one name.
    """
    found: dict[str, Traversable] = {}
    for plant in sorted((root or resources.files("fmus")).iterdir(), key=lambda entry: entry.name):
        systems = plant / "systems"
        if not systems.is_dir():
            continue
        for file in sorted(systems.iterdir(), key=lambda entry: entry.name):
            name = file.name.removesuffix(".toml")
            if name == file.name:
                continue
            if name in found:
                raise ConfigError(f"built-in system {name!r}: expected one file, received two "
                                  f"({found[name]} and {file}); rename one")
            found[name] = file
    return found


def builtin_systems() -> tuple[str, ...]:
    """Names of the built-in systems."""
    return tuple(sorted(builtin_files()))


@contextlib.contextmanager
def builtin_file(name: str) -> Iterator[Path]:
    """The file of the built-in system ``name``, as a path while the context lasts.

    Raises:
        ConfigError: no built-in system of that name (the closest names suggested).
    """
    files = builtin_files()
    if name not in files:
        raise unknown_name("built-in system", name, sorted(files), "(or give a path to a .toml file)")
    with resources.as_file(files[name]) as path:
        yield path
